#pragma once
// A sampled signed distance field: the solid of an arbitrary closed triangle mesh. The samples come
// from a level-set builder outside the core (drape/io/level_set.hpp, OpenVDB); the core only
// stores and samples them, so it needs no mesh or volume library.
//
// Layout: grid point (i, j, k) lies at voxel * (i, j, k) in the local frame, as in OpenVDB. Samples
// are kept in bricks of 8^3 cells (OpenVDB's leaf size) with a one-sample apron, 9^3 floats each,
// so the 8 corners of a cell always lie in one brick and a sample is one index lookup plus 8 loads.
// A dense index over the bricks' bounding box maps brick coordinates to bricks; a missing brick is
// outside the band. Immutable after construction: any number of threads may sample it at once.
#include <drape/sdf.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace drape {

class LevelSetGrid {
 public:
  static constexpr int kCells = 8;                ///< cells per brick side
  static constexpr int kSide = kCells + 1;        ///< samples per brick side (with the apron)
  static constexpr int kSamples = kSide * kSide * kSide;
  using Coord = Eigen::Vector3i;

  /// One brick: `origin` is the grid point of its first sample (a multiple of kCells on each axis);
  /// samples are x fastest, then y, then z.
  struct Brick {
    Coord origin;
    std::array<float, kSamples> samples;
  };

  /// `band`: a lower bound of |phi| wherever no brick is stored (the exterior narrow band's width);
  /// outside the bricks phi is band plus the distance to their bounding box, see sample().
  LevelSetGrid(float voxel, float band, const std::vector<Brick>& bricks);

  /// phi and its unit gradient at a local point: trilinear inside the bricks, the gradient that of
  /// the trilinear interpolant (normalised). Outside the bricks phi is only known to exceed the
  /// band: it is band + the distance to the bricks' bounding box, a lower bound (so culling stays
  /// safe), with that box's outward gradient, so it points away from the solid and is never zero.
  SdfSample sample(const Vec3& x) const;

  float voxel() const { return voxel_; }
  float band() const { return band_; }
  std::size_t brick_count() const { return brick_count_; }
  /// Local bounding box of the stored samples.
  const Vec3& lower() const { return lower_; }
  const Vec3& upper() const { return upper_; }
  std::size_t memory_bytes() const;

 private:
  SdfSample outside(const Vec3& x) const;

  float voxel_, inv_voxel_, band_;
  Coord first_brick_ = Coord::Zero();  ///< brick coordinates of index cell (0, 0, 0)
  Coord dims_ = Coord::Zero();         ///< bricks along each axis of the index
  std::vector<std::int32_t> index_;    ///< brick number or -1, x fastest
  std::vector<float> samples_;         ///< brick b's samples at b * kSamples
  std::size_t brick_count_ = 0;
  Vec3 lower_ = Vec3::Zero(), upper_ = Vec3::Zero();
  Vec3 box_center_ = Vec3::Zero(), box_half_ = Vec3::Zero();
};

}  // namespace drape
