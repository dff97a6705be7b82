#include <drape/motion.hpp>

#include <algorithm>
#include <cassert>

namespace drape {

namespace {

/// Rotation by the rotation vector w (axis times angle in radians).
Quat exp_map(const Vec3& w) {
  const float angle = w.norm();
  return angle > 0.0f ? Quat(Eigen::AngleAxisf(angle, w / angle)) : Quat::Identity();
}

/// The rotation vector of q (the inverse of exp_map), taking the shorter way round.
Vec3 log_map(Quat q) {
  if (q.w() < 0.0f) q.coeffs() = -q.coeffs();
  const Eigen::AngleAxisf aa(q);
  return aa.angle() * aa.axis();
}

}  // namespace

RigidOffset Motion::at(double t) const {
  if (keyframes.empty()) {
    const auto tf = static_cast<float>(t);
    return {tf * velocity, exp_map(tf * angular_velocity), {velocity, angular_velocity}};
  }
  assert(std::is_sorted(keyframes.begin(), keyframes.end(),
                        [](const Keyframe& a, const Keyframe& b) { return a.time < b.time; }));
  if (t <= keyframes.front().time) return {keyframes.front().translation, keyframes.front().rotation, {}};
  if (t >= keyframes.back().time) return {keyframes.back().translation, keyframes.back().rotation, {}};
  const auto next = std::upper_bound(keyframes.begin(), keyframes.end(), t,
                                     [](double time, const Keyframe& k) { return time < k.time; });
  const Keyframe& a = *(next - 1);
  const Keyframe& b = *next;
  const double span = b.time - a.time;
  const auto s = static_cast<float>((t - a.time) / span);
  const auto rate = static_cast<float>(1.0 / span);
  // The offset rotation acts on the left (world frame), so the segment turns by b a^-1.
  const Vec3 turn = log_map(b.rotation * a.rotation.conjugate());
  return {a.translation + s * (b.translation - a.translation), exp_map(s * turn) * a.rotation,
          {rate * (b.translation - a.translation), rate * turn}};
}

}  // namespace drape
