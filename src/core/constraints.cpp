#include <drape/constraints.hpp>

#include <drape/parallel.hpp>

#include "lanes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace drape {

namespace {

using namespace lanes;

/// The ends of four constraints and their inverse masses, lane by lane.
struct LaneEnds {
  V3 a, b;
  F4 wa, wb;
};

/// project_ends on four lanes: its operations in its order, so each lane ends where project_ends
/// leaves that constraint, to the bit (lanes.hpp). Its two early returns are a mask: a lane with
/// no mass to move, or with its ends at one point, keeps them and its multiplier.
[[gnu::always_inline]] inline void project_lanes(LaneEnds& e, F4 rest, F4 alpha_tilde, F4& lambda) {
  const F4 zero = splat(0.0f);
  const F4 w = (e.wa + e.wb) + alpha_tilde;
  const V3 d = e.a - e.b;
  const F4 len2 = dot(d, d);
  const M4 moves = (w != zero) & (len2 != zero);
  const F4 len = lanes::sqrt(len2);
  const F4 scale = ((rest - len) - alpha_tilde * lambda) / (w * len);
  const V3 a = e.a + (e.wa * scale) * d, b = e.b - (e.wb * scale) * d;
  if (all(moves)) {  // the common case: no select
    lambda = lambda + scale * len;
    e.a = a, e.b = b;
    return;
  }
  lambda = select(moves, lambda + scale * len, lambda);
  e.a = select(moves, a, e.a);
  e.b = select(moves, b, e.b);
}

/// One coordinate (or the inverse masses) of a block of 4 x Stride consecutive vertices, as
/// Stride registers of four, turned into columns: column o holds the places o, o + Stride,
/// o + 2 Stride, o + 3 Stride, a lane each.
template <int Stride>
struct BlockColumns {
  F4 v[Stride];
  explicit BlockColumns(const float* from) {
    for (int j = 0; j < Stride; ++j) v[j] = load(from + 4 * j);
    if constexpr (Stride == 2) {
      const F4 lo = v[0], hi = v[1];
      v[0] = even(lo, hi), v[1] = odd(lo, hi);
    } else if constexpr (Stride == 4) {
      transpose(v);
    }
  }
  void store_to(float* to) {
    if constexpr (Stride == 2) interleave(v[0], v[1], v[0], v[1]);
    else if constexpr (Stride == 4) transpose(v);
    for (int j = 0; j < Stride; ++j) store(to + 4 * j, v[j]);
  }
};

struct LaneKernel {
  PassScratch& q;
  std::span<const float> inv_mass;
  float* coordinate[3] = {q.x.data(), q.y.data(), q.z.data()};

  /// One quad: its blocks loaded whole, its lanes projected, the blocks stored whole (their other
  /// places as they were). A paired quad's second ends are a column of its first ends' blocks.
  template <int Stride, bool Paired>
  [[gnu::always_inline]] void quad(const LaneQuad& quad, F4 rest, F4 alpha_tilde, F4& lambda) const {
    constexpr int second_column = Paired ? Stride / 2 : 0;
    using Block = BlockColumns<Stride>;
    using Blocks = std::array<Block, 3>;
    auto blocks_from = [&](Index first) {
      return Blocks{Block(coordinate[0] + first), Block(coordinate[1] + first), Block(coordinate[2] + first)};
    };
    auto column = [](const Blocks& b, int c) { return V3{b[0].v[c], b[1].v[c], b[2].v[c]}; };
    auto put = [](Blocks& b, int c, const V3& v) { b[0].v[c] = v.x, b[1].v[c] = v.y, b[2].v[c] = v.z; };
    Blocks a = blocks_from(quad.first);
    Blocks own_b = Paired ? Blocks{a} : blocks_from(quad.second);
    Blocks& b = Paired ? a : own_b;
    const Block w_first(inv_mass.data() + quad.first);
    const Block w_second = Paired ? w_first : Block(inv_mass.data() + quad.second);
    LaneEnds e{column(a, 0), column(b, second_column), w_first.v[0], w_second.v[second_column]};
    project_lanes(e, rest, alpha_tilde, lambda);
    put(a, 0, e.a);
    put(b, second_column, e.b);
    if constexpr (!Paired)
      for (int k = 0; k < 3; ++k) b[k].store_to(coordinate[k] + quad.second);
    for (int k = 0; k < 3; ++k) a[k].store_to(coordinate[k] + quad.first);
  }

  /// Four constraints from their rest lengths and multipliers (none: a compliance of 0, where the
  /// multipliers play no part, so none are loaded or stored).
  [[gnu::always_inline]] void quad(const LaneQuad& quad, const float* rests, F4 alpha_tilde, float* lambda) const {
    const F4 rest = load(rests);
    F4 lam = lambda ? load(lambda) : splat(0.0f);
    switch (quad.stride * 2 + quad.paired) {
      case 2: this->quad<1, false>(quad, rest, alpha_tilde, lam); break;
      case 4: this->quad<2, false>(quad, rest, alpha_tilde, lam); break;
      case 5: this->quad<2, true>(quad, rest, alpha_tilde, lam); break;
      case 8: this->quad<4, false>(quad, rest, alpha_tilde, lam); break;
      default: this->quad<4, true>(quad, rest, alpha_tilde, lam); break;
    }
    if (lambda) store(lambda, lam);
  }

  /// A constraint of no quad: project_ends on its ends, taken from the three arrays and put back.
  [[gnu::always_inline]] void single(const DistanceConstraint& c, float alpha_tilde, float& lambda) const {
    Vec3 a(q.x[c.a], q.y[c.a], q.z[c.a]), b(q.x[c.b], q.y[c.b], q.z[c.b]);
    project_ends(a, b, inv_mass[c.a], inv_mass[c.b], c.rest, alpha_tilde, lambda);
    q.x[c.a] = a.x(), q.y[c.a] = a.y(), q.z[c.a] = a.z();
    q.x[c.b] = b.x(), q.y[c.b] = b.y(), q.z[c.b] = b.z();
  }
};

}  // namespace

void project_groups(std::span<const GroupPass> passes, std::span<Vec3> p, std::span<const float> inv_mass,
                    float dt_s, PassScratch& scratch) {
  const std::size_t n = p.size();
  scratch.x.resize(n);
  scratch.y.resize(n);
  scratch.z.resize(n);
  const LaneKernel kernel{scratch, inv_mass};
  // Phases: the copy into the scratch, the passes' colours in order, the copy back. A colour's range is
  // its constraints; a piece's ends that fall inside a quad are taken to its end (every piece the
  // same way, so the pieces still cover the colour once). A colour of fewer than two grains is one
  // piece: one thread projects it, cheaper than sharing it.
  constexpr std::size_t grain = 256, vertex_grain = 2048;
  constexpr std::size_t kBatch = 32;  // phases per entry into the scheduler (a grid's group has 8-12 colours)
  struct Phase {
    enum class Kind { CopyIn, Colour, CopyBack } kind;
    const GroupPass* pass = nullptr;  ///< a Colour's
    std::size_t colour = 0;
  };
  std::array<PhaseCounters, kBatch> counters;
  std::array<Phase, kBatch> phases{};
  auto run = [&](std::size_t count) {
    parallel_phases(
        std::span(counters).first(count), scratch.shares, grain,
        [&](std::size_t k) {
          const Phase& ph = phases[k];
          if (ph.kind != Phase::Kind::Colour) return ChunkRange(0, n, vertex_grain);
          const ConstraintGroup& g = ph.pass->group;
          return ChunkRange(0, g.colour_offsets[ph.colour + 1] - g.colour_offsets[ph.colour], grain);
        },
        [&](std::size_t k, const ChunkRange& range) {
          const Phase& ph = phases[k];
          if (ph.kind == Phase::Kind::CopyIn) {
            for (std::size_t i = range.begin(); i != range.end(); ++i)
              scratch.x[i] = p[i].x(), scratch.y[i] = p[i].y(), scratch.z[i] = p[i].z();
            return;
          }
          if (ph.kind == Phase::Kind::CopyBack) {
            for (std::size_t i = range.begin(); i != range.end(); ++i) p[i] = Vec3(scratch.x[i], scratch.y[i], scratch.z[i]);
            return;
          }
          const ConstraintGroup& g = ph.pass->group;
          const float alpha_tilde = ph.pass->compliance / (dt_s * dt_s);
          const auto first_quad = g.quads.begin() + static_cast<std::ptrdiff_t>(g.quad_offsets[ph.colour]),
                     last_quad = g.quads.begin() + static_cast<std::ptrdiff_t>(g.quad_offsets[ph.colour + 1]);
          const std::size_t offset = g.colour_offsets[ph.colour];
          auto by_at = [](const LaneQuad& q, std::size_t j) { return q.at < j; };
          auto past_quad = [&](std::size_t j) {  // j, or the end of the quad j falls inside
            const auto q = std::lower_bound(first_quad, last_quad, j, by_at);  // the first at >= j
            if (q == first_quad) return j;
            const std::size_t before = std::prev(q)->at;  // the last quad starting before j
            return j < before + 4 ? before + 4 : j;
          };
          const std::size_t begin = past_quad(offset + range.begin()), end = past_quad(offset + range.end());
          auto q = std::lower_bound(first_quad, last_quad, begin, by_at);
          const bool compliant = ph.pass->uses_multipliers();
          for (std::size_t j = begin; j < end;) {
            if (q != last_quad && q->at == j) {
              kernel.quad(*q++, &g.rests[j], splat(alpha_tilde), compliant ? &ph.pass->lambda[j] : nullptr);
              j += 4;
            } else {
              float unused = 0.0f;
              kernel.single(g.constraints[j], alpha_tilde, compliant ? ph.pass->lambda[j] : unused);
              ++j;
            }
          }
        });
  };
  std::size_t count = 0;
  auto add = [&](Phase ph) {
    phases[count++] = ph;
    if (count == kBatch) run(std::exchange(count, 0));
  };
  add({Phase::Kind::CopyIn});
  for (const GroupPass& pass : passes)
    for (std::size_t c = 0; c < pass.group.colour_count(); ++c) add({Phase::Kind::Colour, &pass, c});
  add({Phase::Kind::CopyBack});
  if (count > 0) run(count);
}

void project_group(const ConstraintGroup& group, std::span<Vec3> p, std::span<const float> inv_mass,
                   float compliance, float dt_s, std::span<float> lambda, PassScratch& scratch) {
  const GroupPass pass{group, compliance, lambda};
  project_groups({&pass, 1}, p, inv_mass, dt_s, scratch);
}

StrainPeak max_strain(const ConstraintGroup& group, std::span<const Vec3> x) {
  using namespace lanes;
  const std::span<const DistanceConstraint> constraints(group.constraints);
  // In order within each chunk and the chunks joined left to right, the first on ties: the first
  // largest, as one loop over the constraints finds it (the deterministic fold always joins its
  // chunks, so a test on any thread count meets the join). Four strains at a time, each
  // |(x_a - x_b).norm() / rest - 1| to the bit (lanes.hpp).
  auto later_if_larger = [](const StrainPeak& earlier, const StrainPeak& later) {
    return later.strain > earlier.strain ? later : earlier;
  };
  return parallel_deterministic_fold(
      0, constraints.size(), 4096, StrainPeak{},
      [&](const ChunkRange& range, StrainPeak peak) {
        auto take = [&](const DistanceConstraint& c, float strain) {
          if (c.rest > 0.0f && strain > peak.strain) peak = {strain, c.a};
        };
        std::size_t j = range.begin();
        for (; j + 4 <= range.end(); j += 4) {
          const DistanceConstraint* c = &constraints[j];
          const Index a[4] = {c[0].a, c[1].a, c[2].a, c[3].a}, b[4] = {c[0].b, c[1].b, c[2].b, c[3].b};
          const V3 d = V3::gather(x.data(), a) - V3::gather(x.data(), b);
          const F4 ratio = lanes::sqrt(dot(d, d)) / F4{c[0].rest, c[1].rest, c[2].rest, c[3].rest} - splat(1.0f);
          for (int k = 0; k < 4; ++k) take(c[k], std::abs(ratio[k]));
        }
        for (; j < range.end(); ++j) {
          const DistanceConstraint& c = constraints[j];
          take(c, std::abs((x[c.a] - x[c.b]).norm() / c.rest - 1.0f));
        }
        return peak;
      },
      later_if_larger);
}

}  // namespace drape
