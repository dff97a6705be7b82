#pragma once
// A sphere's field at four points at a time (lanes.hpp), private to the core: TypedShape<Sphere>::sample
// written lane-wise in its order of operations, so each lane is its result to the bit (tested). It
// depends on the solids alone, so the solids' own loops (nearest_solids) take it as the contact
// search does (sphere_lanes.hpp).
#include <drape/sdf.hpp>

#include "lanes.hpp"

#include <cstddef>
#include <span>
#include <type_traits>

namespace drape {

struct SphereField {
  const TypedShape<Sphere>& shape;
  lanes::V3 centre = lanes::V3::splat(shape.transform.translation);

  struct Field {
    lanes::F4 phi;
    lanes::V3 grad;
  };

  /// TypedShape<Sphere>::sample at four points.
  Field sample(const lanes::V3& point) const {
    using namespace lanes;
    const V3 d = point - centre;
    const F4 inverse_scale = splat(shape.inverse_scale);
    auto along = [&](const Vec3& axis) {
      return inverse_scale * ((splat(axis.x()) * d.x + splat(axis.y()) * d.y) + splat(axis.z()) * d.z);
    };
    const V3 local{along(shape.axes[0]), along(shape.axes[1]), along(shape.axes[2])};
    const F4 n = lanes::sqrt(dot(local, local));
    const F4 phi = (n - splat(shape.geometry.radius)) * splat(shape.transform.scale);
    const M4 has_direction = n > splat(0.0f);
    const V3 direction = select(has_direction, (splat(1.0f) / n) * local, V3::splat(Vec3::UnitY()));
    auto component = [&](int k) {
      return (direction.x * splat(shape.axes[0][k]) + direction.y * splat(shape.axes[1][k])) +
             direction.z * splat(shape.axes[2][k]);
    };
    return {phi, {component(0), component(1), component(2)}};
  }
};

/// f(i, shape.sample(x[i])) for i in [begin, end), in order: four points at a time on a sphere.
template <class S, class F>
void for_each_sample(const S& shape, std::span<const Vec3> x, std::size_t begin, std::size_t end, F&& f) {
  std::size_t i = begin;
  if constexpr (std::is_same_v<S, TypedShape<Sphere>>) {
    const SphereField sphere{shape};
    for (; i + 4 <= end; i += 4) {
      const Index at[4] = {static_cast<Index>(i), static_cast<Index>(i + 1), static_cast<Index>(i + 2),
                           static_cast<Index>(i + 3)};
      const SphereField::Field field = sphere.sample(lanes::V3::gather(x.data(), at));
      for (int k = 0; k < 4; ++k) f(i + static_cast<std::size_t>(k), SdfSample{field.phi[k], field.grad.lane(k)});
    }
  }
  for (; i < end; ++i) f(i, shape.sample(x[i]));
}

}  // namespace drape
