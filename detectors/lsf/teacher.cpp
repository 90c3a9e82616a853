// Teacher freezing and EMA (teacher.h), after 3DOD-LSF update_ema_model
// (ema_param.mul_(alpha).add_(param, alpha = 1 - alpha) over model.parameters()).
#include "detectors/lsf/teacher.h"

#include "lib/core/check.h"

namespace lsf::det {
namespace {

template <class T> void blend(Tensor& t, const Tensor& s, double m) {
    T* p = t.data<T>();
    const T* q = s.data<T>();
    for (int64_t i = 0; i < t.numel(); ++i) p[i] = T(m * double(p[i]) + (1.0 - m) * double(q[i]));
}

}  // namespace

void freeze_teacher(nn::Module& teacher) {
    teacher.requires_grad_(false);
    teacher.eval();
}

void ema_update(nn::Module& teacher, const nn::Module& student, double momentum) {
    LSF_CHECK(momentum >= 0 && momentum <= 1, "ema_update: momentum %g outside [0, 1]", momentum);
    std::vector<nn::NamedTensor> tp = teacher.named_parameters(), sp = student.named_parameters();
    LSF_CHECK(tp.size() == sp.size(), "ema_update: teacher has %zu parameters, student %zu", tp.size(), sp.size());
    for (size_t i = 0; i < tp.size(); ++i) {
        Tensor& t = tp[i].tensor;
        const Tensor& s = sp[i].tensor;
        LSF_CHECK(tp[i].name == sp[i].name && t.shape() == s.shape() && t.dtype() == s.dtype(),
                  "ema_update: teacher parameter %s %s does not match student parameter %s %s", tp[i].name.c_str(),
                  t.str().c_str(), sp[i].name.c_str(), s.str().c_str());
        if (t.dtype() == DType::f32) blend<float>(t, s, momentum);
        else if (t.dtype() == DType::f64) blend<double>(t, s, momentum);
        else LSF_FAIL("ema_update: parameter %s has dtype %s", tp[i].name.c_str(), dtype_name(t.dtype()));
    }
}

void update_teacher(TeacherMode mode, nn::Module& teacher, const nn::Module& student, double momentum) {
    if (mode == TeacherMode::Ema) ema_update(teacher, student, momentum);
}

}  // namespace lsf::det
