#pragma once
// Four floats in one register (the GCC/Clang vector extension: SSE on x86-64, NEON on arm64), for
// four elements at a time: the contact search's closed forms, stable's cells and vertex contacts,
// the constraint pass's quads (with block loads and stores), the solids' samples (sphere_field.hpp),
// the strain's maximum and the damping. Each operation is the IEEE one of
// the scalar code, lane by lane, and the core is built without contraction into fused
// multiply-adds (CMakeLists.txt), so a lane's result is the scalar code's to the bit wherever the
// operations are written in its order. Eigen sums a 3-vector's dot product as x + (y + z): dot()
// does the same. A branch becomes a select: every case is computed, the one the branch would
// take is kept.
#include <drape/math.hpp>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace drape::lanes {

using F4 = float __attribute__((vector_size(16)));
using M4 = std::int32_t __attribute__((vector_size(16)));  ///< a comparison: all bits set in a lane where true

inline F4 splat(float v) { return F4{v, v, v, v}; }
inline F4 select(M4 where, F4 yes, F4 no) {
  return std::bit_cast<F4>((where & std::bit_cast<M4>(yes)) | (~where & std::bit_cast<M4>(no)));
}
inline F4 sqrt(F4 v) {
#if defined(__SSE__)
  return std::bit_cast<F4>(_mm_sqrt_ps(std::bit_cast<__m128>(v)));
#else
  return F4{std::sqrt(v[0]), std::sqrt(v[1]), std::sqrt(v[2]), std::sqrt(v[3])};
#endif
}

/// Whether every lane of a comparison holds.
inline bool all(M4 m) {
#if defined(__SSE__)
  return _mm_movemask_ps(std::bit_cast<__m128>(m)) == 0xF;
#else
  return m[0] && m[1] && m[2] && m[3];
#endif
}

/// Four consecutive floats from p (no alignment asked), and back.
inline F4 load(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, F4 v) { std::memcpy(p, &v, sizeof v); }
/// Of eight consecutive floats lo, hi: the four at every other place from `First` (0: the even
/// places, 1: the odd ones).
template <int First>
inline F4 every_other(F4 lo, F4 hi) {
#if defined(__SSE__)
  return std::bit_cast<F4>(_mm_shuffle_ps(std::bit_cast<__m128>(lo), std::bit_cast<__m128>(hi),
                                          _MM_SHUFFLE(First + 2, First, First + 2, First)));
#else
  return F4{lo[First], lo[First + 2], hi[First], hi[First + 2]};
#endif
}
inline F4 even(F4 lo, F4 hi) { return every_other<0>(lo, hi); }
inline F4 odd(F4 lo, F4 hi) { return every_other<1>(lo, hi); }
/// even and odd undone: the eight floats whose even places are e and odd places o, as lo, hi.
inline void interleave(F4 e, F4 o, F4& lo, F4& hi) {
#if defined(__SSE__)
  lo = std::bit_cast<F4>(_mm_unpacklo_ps(std::bit_cast<__m128>(e), std::bit_cast<__m128>(o)));
  hi = std::bit_cast<F4>(_mm_unpackhi_ps(std::bit_cast<__m128>(e), std::bit_cast<__m128>(o)));
#else
  lo = F4{e[0], o[0], e[1], o[1]};
  hi = F4{e[2], o[2], e[3], o[3]};
#endif
}

/// The 4 x 4 matrix whose rows are v[0..3], transposed in place.
inline void transpose(F4 (&v)[4]) {
#if defined(__SSE__)
  __m128 r0 = std::bit_cast<__m128>(v[0]), r1 = std::bit_cast<__m128>(v[1]), r2 = std::bit_cast<__m128>(v[2]),
         r3 = std::bit_cast<__m128>(v[3]);
  _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
  v[0] = std::bit_cast<F4>(r0), v[1] = std::bit_cast<F4>(r1), v[2] = std::bit_cast<F4>(r2), v[3] = std::bit_cast<F4>(r3);
#else
  F4 t[4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) t[i][j] = v[j][i];
  for (int i = 0; i < 4; ++i) v[i] = t[i];
#endif
}

/// Four 3-vectors, one per lane.
struct V3 {
  F4 x, y, z;
  static V3 splat(const Vec3& v) { return {lanes::splat(v.x()), lanes::splat(v.y()), lanes::splat(v.z())}; }
  /// The points p[i[0]] .. p[i[3]].
  static V3 gather(const Vec3* p, const Index (&i)[4]) {
    return {F4{p[i[0]].x(), p[i[1]].x(), p[i[2]].x(), p[i[3]].x()},
            F4{p[i[0]].y(), p[i[1]].y(), p[i[2]].y(), p[i[3]].y()},
            F4{p[i[0]].z(), p[i[1]].z(), p[i[2]].z(), p[i[3]].z()}};
  }
  /// The four consecutive points p[0] .. p[3]: three vector loads of their twelve floats, sorted
  /// into coordinates by shuffles (a gather loads and inserts one float at a time).
  static V3 load(const Vec3* p) {
    static_assert(sizeof(Vec3) == 3 * sizeof(float));
    const float* f = p->data();
    // a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3
    const F4 a = lanes::load(f), b = lanes::load(f + 4), c = lanes::load(f + 8);
    return {__builtin_shufflevector(__builtin_shufflevector(a, b, 0, 3, 6, 7), c, 0, 1, 2, 5),
            __builtin_shufflevector(__builtin_shufflevector(a, b, 1, 4, 7, 0), c, 0, 1, 2, 6),
            __builtin_shufflevector(__builtin_shufflevector(a, b, 2, 5, 0, 0), c, 0, 1, 4, 7)};
  }
  /// load undone: the lanes stored as the four consecutive points p[0] .. p[3].
  void store(Vec3* p) const {
    float* f = p->data();
    lanes::store(f, __builtin_shufflevector(__builtin_shufflevector(x, y, 0, 4, 1, 1), z, 0, 1, 4, 2));
    lanes::store(f + 4, __builtin_shufflevector(__builtin_shufflevector(y, z, 1, 5, 2, 6), x, 0, 1, 6, 2));
    lanes::store(f + 8, __builtin_shufflevector(__builtin_shufflevector(z, x, 2, 7, 3, 3), y, 0, 1, 7, 2));
  }
  Vec3 lane(int k) const { return {x[k], y[k], z[k]}; }
};
inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(F4 s, const V3& v) { return {s * v.x, s * v.y, s * v.z}; }
inline F4 dot(const V3& a, const V3& b) { return a.x * b.x + (a.y * b.y + a.z * b.z); }
/// a x b, each component in Eigen's cross()'s order of operations.
inline V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V3 select(M4 where, const V3& yes, const V3& no) {
  return {select(where, yes.x, no.x), select(where, yes.y, no.y), select(where, yes.z, no.z)};
}

}  // namespace drape::lanes
