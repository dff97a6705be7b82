#pragma once
// The sphere's closed forms four lanes at a time (lanes.hpp), private to the core: the contact
// search's deepest points of faces and edges, and the stable response's vertex contacts inside the
// solve (the field at points alone is sphere_field.hpp's). Each lane is the scalar code's result to the bit (tested).
#include <drape/contact_search.hpp>

#include "sphere_field.hpp"

namespace drape {

/// The sphere's deepest points of four faces or edges at once: closed_form's projection of the
/// centre, written lane-wise in its order of operations (lanes.hpp), and the field there
/// (SphereField), so each lane is closed_form's result to the bit (tested against it).
struct SphereLanes : SphereField {
  struct Deepest {
    lanes::V3 point, bary;
    Field field;
  };

  /// project_on_triangle's seven cases, each computed, the first that holds kept. Forced inline:
  /// GCC called it, and its ten registers of results went through the stack (the search 2.5% slower).
  [[gnu::always_inline]] Deepest deepest(const lanes::V3& a, const lanes::V3& b, const lanes::V3& c) const {
    using namespace lanes;
    const F4 zero = splat(0.0f), one = splat(1.0f);
    const V3 ab = b - a, ac = c - a, ap = centre - a, bp = centre - b, cp = centre - c;
    const F4 d1 = dot(ab, ap), d2 = dot(ac, ap), d3 = dot(ab, bp), d4 = dot(ac, bp), d5 = dot(ab, cp),
             d6 = dot(ac, cp);
    const F4 vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    const F4 area = va + vb + vc;
    const F4 denom = one / area;
    const F4 v = vb * denom, w = vc * denom;
    const M4 sliver = ~(area > zero);
    V3 point = select(sliver, a, (a + v * ab) + w * ac);
    V3 bary = select(sliver, V3{one, zero, zero}, V3{(one - v) - w, v, w});
    auto keep = [&](M4 where, const V3& p, const V3& weights) {
      point = select(where, p, point);
      bary = select(where, weights, bary);
    };
    const F4 t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    keep((va <= zero) & ((d4 - d3) >= zero) & ((d5 - d6) >= zero) & ((d4 - d3) + (d5 - d6) > zero), b + t_bc * (c - b),
         {zero, one - t_bc, t_bc});
    const F4 t_ac = d2 / (d2 - d6);
    keep((vb <= zero) & (d2 >= zero) & (d6 <= zero) & (d2 - d6 > zero), a + t_ac * ac, {one - t_ac, zero, t_ac});
    keep((d6 >= zero) & (d5 <= d6), c, {zero, zero, one});
    const F4 t_ab = d1 / (d1 - d3);
    keep((vc <= zero) & (d1 >= zero) & (d3 <= zero) & (d1 - d3 > zero), a + t_ab * ab, {one - t_ab, t_ab, zero});
    keep((d3 >= zero) & (d4 <= d3), b, {zero, one, zero});
    keep((d1 <= zero) & (d2 <= zero), a, {one, zero, zero});
    return {point, bary, sample(point)};
  }

  /// project_on_segment: t = clamp((q - a).(b - a) / |b - a|^2, 0, 1), 0 on a point.
  Deepest deepest(const lanes::V3& a, const lanes::V3& b) const {
    using namespace lanes;
    const F4 zero = splat(0.0f), one = splat(1.0f);
    const V3 ab = b - a;
    const F4 len2 = dot(ab, ab);
    const F4 t0 = dot(centre - a, ab) / len2;
    const F4 t = select(len2 > zero, select(t0 < zero, zero, select(one < t0, one, t0)), zero);
    const V3 point = a + t * ab;
    return {point, {one - t, t, zero}, sample(point)};
  }
};

}  // namespace drape
