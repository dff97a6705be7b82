#include <drape/level_set.hpp>

#include <algorithm>
#include <cassert>
#include <limits>

namespace drape {

LevelSetGrid::LevelSetGrid(float voxel, float band, const std::vector<Brick>& bricks)
    : voxel_(voxel), inv_voxel_(1.0f / voxel), band_(band), brick_count_(bricks.size()) {
  assert(voxel > 0.0f && band >= 0.0f);
  if (bricks.empty()) return;
  Coord low = Coord::Constant(std::numeric_limits<int>::max()), high = Coord::Constant(std::numeric_limits<int>::min());
  for (const Brick& b : bricks) {
    assert(b.origin.x() % kCells == 0 && b.origin.y() % kCells == 0 && b.origin.z() % kCells == 0);
    low = low.cwiseMin(b.origin / kCells);
    high = high.cwiseMax(b.origin / kCells);
  }
  first_brick_ = low;
  dims_ = high - low + Coord::Ones();
  index_.assign(static_cast<std::size_t>(dims_.x()) * static_cast<std::size_t>(dims_.y()) *
                    static_cast<std::size_t>(dims_.z()),
                -1);
  samples_.resize(bricks.size() * kSamples);
  for (std::size_t n = 0; n < bricks.size(); ++n) {
    const Coord b = bricks[n].origin / kCells - first_brick_;
    index_[static_cast<std::size_t>(b.x() + dims_.x() * (b.y() + dims_.y() * b.z()))] = static_cast<std::int32_t>(n);
    std::copy(bricks[n].samples.begin(), bricks[n].samples.end(), samples_.begin() + static_cast<std::ptrdiff_t>(n * kSamples));
  }
  lower_ = voxel_ * (low * kCells).cast<float>();
  upper_ = voxel_ * ((high + Coord::Ones()) * kCells).cast<float>();
  box_center_ = 0.5f * (lower_ + upper_);
  box_half_ = 0.5f * (upper_ - lower_);
}

std::size_t LevelSetGrid::memory_bytes() const {
  return sizeof(*this) + index_.size() * sizeof(std::int32_t) + samples_.size() * sizeof(float);
}

SdfSample LevelSetGrid::outside(const Vec3& x) const {
  // Every point within the band of the surface lies in a brick, so a point outside the bricks is
  // at least `band` from the surface, and outside their box further by its distance to the box.
  const Vec3 d = x - box_center_;
  const Vec3 q = d.cwiseAbs() - box_half_;
  const Vec3 out = q.cwiseMax(0.0f);
  const float out_len = out.norm();
  const Vec3 signs = d.unaryExpr([](float v) { return v < 0.0f ? -1.0f : 1.0f; });
  if (out_len > 0.0f) return {band_ + out_len, Vec3(out.cwiseProduct(signs) / out_len)};
  // Inside the box but in no brick: a pocket beyond the band. Point towards the nearest box face.
  Eigen::Index axis = 0;
  q.maxCoeff(&axis);
  Vec3 grad = Vec3::Zero();
  grad[axis] = signs[axis];
  return {band_, grad};
}

SdfSample LevelSetGrid::sample(const Vec3& x) const {
  // Outside the box (this also keeps the float-to-int conversion below in range).
  if (!((x.array() >= lower_.array()).all() && (x.array() < upper_.array()).all())) return outside(x);
  const Vec3 g = x * inv_voxel_;
  const Vec3 floor = g.array().floor();
  const Coord cell = floor.cast<int>();
  const Vec3 t = g - floor;
  const Coord brick = Coord(cell.x() >> 3, cell.y() >> 3, cell.z() >> 3) - first_brick_;  // floor division by 8
  static_assert(kCells == 8);
  if ((brick.array() < 0).any() || (brick.array() >= dims_.array()).any()) return outside(x);
  const std::int32_t n = index_[static_cast<std::size_t>(brick.x() + dims_.x() * (brick.y() + dims_.y() * brick.z()))];
  if (n < 0) return outside(x);

  constexpr int dy = kSide, dz = kSide * kSide;
  const float* s = samples_.data() + static_cast<std::size_t>(n) * kSamples +
                   ((cell.x() & 7) + dy * (cell.y() & 7) + dz * (cell.z() & 7));
  const float c000 = s[0], c100 = s[1], c010 = s[dy], c110 = s[dy + 1];
  const float c001 = s[dz], c101 = s[dz + 1], c011 = s[dz + dy], c111 = s[dz + dy + 1];
  const float tx = t.x(), ty = t.y(), tz = t.z();
  // Trilinear interpolation and its exact partial derivatives (per cell; times 1/voxel in world).
  const float c00 = c000 + tx * (c100 - c000), c10 = c010 + tx * (c110 - c010);
  const float c01 = c001 + tx * (c101 - c001), c11 = c011 + tx * (c111 - c011);
  const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
  const float phi = c0 + tz * (c1 - c0);
  const float dx0 = (c100 - c000) + ty * ((c110 - c010) - (c100 - c000));
  const float dx1 = (c101 - c001) + ty * ((c111 - c011) - (c101 - c001));
  const Vec3 grad(dx0 + tz * (dx1 - dx0), (c10 - c00) + tz * ((c11 - c01) - (c10 - c00)), c1 - c0);
  // A distance field changes by about a voxel per cell; a flat cell (all corners at the clamped
  // band value) has no direction of its own and takes the outside field's.
  const float length = grad.norm();
  if (!(length > 1e-3f * voxel_)) return {phi, outside(x).grad};
  return {phi, grad / length};
}

SdfSample sample_local(const LevelSet& s, const Vec3& x) { return s.grid->sample(x); }

}  // namespace drape
