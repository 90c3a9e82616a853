// A blank (black) PNG of a given size, written without libpng (lib/ does not use it), for the
// simulated datasets' training/image_2/: the simulator has no camera, but KITTI tools read the
// image size from image_2 (OpenPCDet get_image_shape, FOV_POINTS_ONLY). 1-bit grayscale, one
// fixed-Huffman deflate block of run-length matches: about 400 bytes for 1242 x 375.
#pragma once
#include <cstdint>
#include <vector>

namespace lsf::sim {

std::vector<uint8_t> blank_png(int width, int height);

}  // namespace lsf::sim
