// Frame simulation (simulator.h): scene -> rays -> points -> KITTI labels. Per ray, in order:
// cast (first hit wins; the ground is raised by this ray's roughness draw), count the objects
// the ray crosses (occlusion statistics, before dropout), then apply dropout, range noise along
// the ray, the range limits and the intensity model (reflectivity * cos(incidence) + noise,
// clipped to [0, 1]). Every draw comes from the ray's own stream.
#include "lib/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/sim/blank_png.h"
#include "lib/sim/raycast.h"
#include "lib/core/rng.h"

namespace lsf::sim {

namespace {

struct BeamOut {
    std::vector<float> xyzi;        // (n, 4)
    std::vector<int32_t> object;    // (n,)
    std::vector<int> hit, crossed;  // per scene object
};

// A cheap, bounded approximation of a standard normal draw: the Irwin-Hall sum of eight 16-bit
// uniforms, centred and scaled to unit variance (|x| <= 4.9). Box-Muller's log and cos were 40 %
// of the simulation time; sensor noise does not need Gaussian tails.
inline double approx_normal(lsf::Rng& rng) {
    uint64_t a = rng.next_u64(), b = rng.next_u64();
    uint64_t sum = 0;
    for (int k = 0; k < 4; ++k) sum += ((a >> (16 * k)) & 0xFFFF) + ((b >> (16 * k)) & 0xFFFF);
    return (double(sum) / 65536.0 - 4.0) * 1.224744871391589;  // sqrt(12 / 8)
}

// Per-azimuth ray constants shared by all beams of a frame.
struct AzimuthTable {
    std::vector<double> cos_az, sin_az;
    std::vector<int> sector;
};

// Casts one beam's rays; the result depends only on (key, beam), not on the thread. Random
// draws are made only where used, in a fixed order, from the ray's own stream.
void cast_beam(const RayCaster& caster, const Scene& scene, const SensorSpec& s, double elevation,
               const AzimuthTable& az, uint64_t key, int beam, double roughness, BeamOut* out) {
    const size_t n_az = az.sector.size();
    out->hit.assign(scene.objects.size(), 0);
    out->crossed.assign(scene.objects.size(), 0);
    out->xyzi.reserve(n_az * 4);
    out->object.reserve(n_az);
    std::vector<int32_t> crossed;
    const double ce = std::cos(elevation), se = std::sin(elevation), te = std::tan(elevation);
    for (size_t k = 0; k < n_az; ++k) {
        lsf::Rng rng = lsf::Rng::from_stream(key, uint64_t(beam) * n_az + k);
        Ray ray;
        ray.dx = ce * az.cos_az[k];
        ray.dy = ce * az.sin_az[k];
        ray.dz = se;
        ray.tan_el = te;
        ray.sector = az.sector[k];
        double ground_dz = roughness > 0 ? roughness * approx_normal(rng) : 0.0;
        RayHit h = caster.cast(ray, s.max_range, ground_dz);
        if (h.prim == -2) continue;  // sky: no return
        int32_t obj = h.prim >= 0 ? scene.prims[size_t(h.prim)].object : -1;
        if (!scene.objects.empty()) {
            caster.crossed_objects(ray, s.max_range, &crossed);
            for (int32_t o : crossed) ++out->crossed[size_t(o)];
            if (obj >= 0) ++out->hit[size_t(obj)];
        }
        if (s.dropout > 0 && rng.uniform() < s.dropout) continue;
        double t = h.t + (s.range_noise_std > 0 ? s.range_noise_std * approx_normal(rng) : 0.0);
        if (t < s.min_range || t > s.max_range) continue;
        double refl = h.prim >= 0 ? scene.prims[size_t(h.prim)].reflectivity : scene.ground_reflectivity;
        double noise = s.intensity_noise_std > 0 ? s.intensity_noise_std * approx_normal(rng) : 0.0;
        double inten = std::min(1.0, std::max(0.0, refl * h.cos_incidence + noise));
        out->xyzi.push_back(float(t * ray.dx));
        out->xyzi.push_back(float(t * ray.dy));
        out->xyzi.push_back(float(t * ray.dz));
        out->xyzi.push_back(float(inten));
        out->object.push_back(obj);
    }
}

// Truncation, 2-D box and camera visibility of a camera box (docs/geometry.md).
struct ImageFacts {
    std::array<double, 4> bbox{};
    double truncation = 0;
    bool visible = false;  // in front of the camera and overlapping the image
};

ImageFacts image_facts(const CameraBox& cam, const Calib& calib) {
    ImageFacts f;
    Corners c = camera_box_corners(cam);
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    int in_front = 0;
    for (const Vec3& p : c) {
        if (p[2] <= 0.1) continue;
        Vec3 q = rect_to_image(p, calib);
        ++in_front;
        u0 = std::min(u0, q[0]);
        v0 = std::min(v0, q[1]);
        u1 = std::max(u1, q[0]);
        v1 = std::max(v1, q[1]);
    }
    if (in_front == 0) {
        f.truncation = 1;
        return f;
    }
    double cu0 = std::clamp(u0, 0.0, kImageWidth - 1.0), cu1 = std::clamp(u1, 0.0, kImageWidth - 1.0);
    double cv0 = std::clamp(v0, 0.0, kImageHeight - 1.0), cv1 = std::clamp(v1, 0.0, kImageHeight - 1.0);
    double area = (u1 - u0) * (v1 - v0), clipped = (cu1 - cu0) * (cv1 - cv0);
    f.bbox = {cu0, cv0, cu1, cv1};
    f.visible = clipped > 0 && cam.z > 0;
    double outside = area > 0 ? 1.0 - clipped / area : 1.0;
    f.truncation = std::clamp(std::max(outside, (8 - in_front) / 8.0), 0.0, 1.0);
    return f;
}

KittiObject make_label(const SceneObject& o, const Calib& calib, bool full_circle, int hit, int crossed) {
    KittiObject k;
    k.type = o.type;
    k.box = lidar_to_camera(o.box, calib);
    k.box.ry = limit_period(k.box.ry);
    k.alpha = limit_period(-std::atan2(-o.box.y, o.box.x) + k.box.ry);
    ImageFacts f = image_facts(k.box, calib);
    if (full_circle && !f.visible) {  // OpenPCDet's dummy box for 360-degree data
        k.bbox = {0, 0, 50, 50};
        k.truncated = 0;
        k.occluded = 0;
    } else {
        k.bbox = f.bbox;
        k.truncated = f.truncation;
        k.occluded = occlusion_level(hit, crossed);
    }
    return k;
}

}  // namespace

int occlusion_level(int rays_hit, int rays_crossed) {
    if (rays_crossed <= 0) return 3;
    double f = double(rays_hit) / rays_crossed;
    return f >= 0.8 ? 0 : f >= 0.4 ? 1 : 2;
}

Calib simulator_calib() {
    Calib c;
    c.P2 = {721.5377, 0, 609.5593, 44.85728, 0, 721.5377, 172.854, 0.2163791, 0, 0, 1, 0.002745884};
    c.R0_rect = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    c.Tr_velo_to_cam = {0, -1, 0, -0.004069766, 0, 0, -1, -0.07631618, 1, 0, 0, -0.2717806};
    return c;
}

uint64_t frame_seed(uint64_t seed, int64_t frame_index) {
    return lsf::Rng::from_stream(seed, uint64_t(frame_index)).next_u64();
}

SimFrame simulate_frame(const SimProfile& profile, uint64_t seed, int64_t frame_index) {
    const SensorSpec& s = profile.sensor;
    uint64_t fs = frame_seed(seed, frame_index);
    SimFrame fr;
    fr.scene = generate_scene(profile, lsf::Rng::from_stream(fs, 1).next_u64());
    fr.calib = simulator_calib();
    const Scene& scene = fr.scene;
    RayCaster caster(scene);
    std::vector<double> elev = beam_elevations(s), azimuths = ray_azimuths(s);
    AzimuthTable az;
    for (double a : azimuths) {
        az.cos_az.push_back(std::cos(a));
        az.sin_az.push_back(std::sin(a));
        az.sector.push_back(caster.sector_of(a));
    }
    LSF_CHECK(int(elev.size()) == s.beams && s.beams <= 256, "profile %s: %d beams", s.name.c_str(), s.beams);
    std::vector<BeamOut> beams(elev.size());
    uint64_t key = lsf::Rng::from_stream(fs, 2).next_u64();
#pragma omp parallel for schedule(dynamic, 1)
    for (int b = 0; b < int(elev.size()); ++b)
        cast_beam(caster, scene, s, elev[size_t(b)], az, key, b, profile.scene.roughness, &beams[size_t(b)]);

    size_t n_obj = scene.objects.size(), total = 0;
    for (const BeamOut& b : beams) total += b.object.size();
    fr.points.dim = 4;
    fr.points.data.reserve(total * 4);
    fr.points.ring.reserve(total);
    fr.point_object.reserve(total);
    fr.rays_hit.assign(n_obj, 0);
    fr.rays_crossed.assign(n_obj, 0);
    for (size_t b = 0; b < beams.size(); ++b) {
        const BeamOut& o = beams[b];
        fr.points.data.insert(fr.points.data.end(), o.xyzi.begin(), o.xyzi.end());
        fr.points.ring.insert(fr.points.ring.end(), o.object.size(), uint8_t(b));
        fr.point_object.insert(fr.point_object.end(), o.object.begin(), o.object.end());
        for (size_t j = 0; j < n_obj; ++j) {
            fr.rays_hit[j] += o.hit[j];
            fr.rays_crossed[j] += o.crossed[j];
        }
    }
    bool full_circle = profile.scene.label_fov_deg[1] - profile.scene.label_fov_deg[0] >= 360.0 - 1e-9;
    for (size_t j = 0; j < n_obj; ++j) {
        if (!scene.objects[j].labelled) continue;
        fr.labels.push_back(make_label(scene.objects[j], fr.calib, full_circle, fr.rays_hit[j], fr.rays_crossed[j]));
        fr.label_object.push_back(int32_t(j));
    }
    return fr;
}

void write_sim_frame(const std::string& root, const std::string& id, const SimFrame& frame) {
    std::string base = root + "/training/";
    for (const char* d : {"velodyne", "ring", "label_2", "calib", "image_2"}) std::filesystem::create_directories(base + d);
    write_kitti_velodyne(base + "velodyne/" + id + ".bin", frame.points);
    write_kitti_ring(base + "ring/" + id + ".bin", frame.points.ring);
    write_kitti_label(base + "label_2/" + id + ".txt", frame.labels);
    write_kitti_calib(base + "calib/" + id + ".txt", frame.calib);
    static const std::vector<uint8_t> png = blank_png(kImageWidth, kImageHeight);
    write_file_atomic(base + "image_2/" + id + ".png", png.data(), png.size());
}

}  // namespace lsf::sim
