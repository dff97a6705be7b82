#include <drape/sdf.hpp>

#include <drape/parallel.hpp>

#include "sphere_field.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace drape {

SdfSample sample_local(const Union& s, const Vec3& x) {
  SdfSample best{std::numeric_limits<float>::infinity(), Vec3::UnitY()};
  for (const Shape& child : s.children) {
    const SdfSample c = child.sample(x);
    if (c.phi < best.phi) best = c;
  }
  return best;
}

void place_at(Solid& solid, const Transform& rest, double t) {
  const RigidOffset offset = solid.motion.at(t);
  solid.shape.transform.translation = rest.translation + offset.translation;
  solid.shape.transform.rotation = (offset.rotation * rest.rotation).normalized();
  solid.shape.transform.scale = rest.scale;
  solid.velocity = offset.velocity;
}

SolidSample nearest_solid(const std::vector<Solid>& solids, const Vec3& x) {
  SolidSample best{{std::numeric_limits<float>::infinity(), Vec3::UnitY()}, 0};
  for (std::size_t k = 0; k < solids.size(); ++k) {
    const SdfSample c = solids[k].shape.sample(x);
    if (c.phi < best.sdf.phi) best = {c, k};
  }
  return best;
}

void nearest_solids(const std::vector<Solid>& solids, std::span<const Vec3> x, std::span<SolidSample> out) {
  parallel_chunks(0, x.size(), 2048, [&](const ChunkRange& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i)
      out[i] = {{std::numeric_limits<float>::infinity(), Vec3::UnitY()}, 0};
    for (std::size_t k = 0; k < solids.size(); ++k) {
      solids[k].shape.visit([&](const auto& shape) {
        for_each_sample(shape, x, range.begin(), range.end(), [&](std::size_t i, const SdfSample& c) {
          if (c.phi < out[i].sdf.phi) out[i] = {c, k};
        });
      });
    }
  });
}

SdfSample sample_solids(const std::vector<Solid>& solids, const Vec3& x) { return nearest_solid(solids, x).sdf; }

}  // namespace drape
