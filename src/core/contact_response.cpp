#include <drape/contact_response.hpp>

#include <drape/parallel.hpp>

namespace drape {

std::span<const ResponseMethod> all_response_methods() {
  static constexpr ResponseMethod methods[] = {ResponseMethod::Baseline, ResponseMethod::Proposed,
                                               ResponseMethod::Stable};
  return methods;
}

std::string_view to_string(ResponseMethod m) {
  switch (m) {
    case ResponseMethod::Baseline: return "baseline";
    case ResponseMethod::Proposed: return "proposed";
    case ResponseMethod::Stable: return "stable";
  }
  return "?";
}

std::optional<ResponseMethod> parse_response_method(std::string_view name) {
  if (name == "baseline") return ResponseMethod::Baseline;
  if (name == "proposed") return ResponseMethod::Proposed;
  if (name == "stable") return ResponseMethod::Stable;
  return std::nullopt;
}

namespace {

/// The push of a contact's `corner` (eq. 2-4, computed by the search: corner_pushes), added to
/// that corner's sum.
void add_contact(CorrectionSum& sum, const Contact& c, int corner, const Solid& solid, bool moving) {
  const float push = c.push[corner];
  if (push == kNoPush) return;
  sum.add(push, c.normal, solid, c.point, moving);
}

}  // namespace

void gather_corrections(const ClothTopology& topology, const ContactSet& contacts, const std::vector<Solid>& solids,
                        std::span<VertexCorrection> out) {
  const std::size_t ns = contacts.solid_count;
  if (ns == 0) {
    std::fill(out.begin(), out.end(), VertexCorrection{});
    return;
  }
  const std::size_t nf = contacts.faces.size() / ns, ne = contacts.edges.size() / ns,
                    nv = contacts.vertices.size() / ns;
  parallel_chunks(0, out.size(), 1024, [&](const ChunkRange& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      VertexCorrection& vc = out[i];
      if (!contacts.touched[i]) {
        if (vc.contributions != 0) vc = VertexCorrection{};
        continue;
      }
      CorrectionSum acc;
      for (std::size_t s = 0; s < ns; ++s) {
        const Solid& solid = solids[s];
        const bool moving = !solid.velocity.at_rest();
        if (nf > 0) {
          for (std::size_t k = topology.vertex_faces.offsets[i]; k < topology.vertex_faces.offsets[i + 1]; ++k) {
            const Incidence inc = topology.vertex_faces.entries[k];
            if (const Contact* c = contacts.faces.active(s * nf + inc.element))
              add_contact(acc, *c, static_cast<int>(inc.corner), solid, moving);
          }
        }
        if (ne > 0) {
          for (std::size_t k = topology.vertex_edges.offsets[i]; k < topology.vertex_edges.offsets[i + 1]; ++k) {
            const Incidence inc = topology.vertex_edges.entries[k];
            if (const Contact* c = contacts.edges.active(s * ne + inc.element))
              add_contact(acc, *c, static_cast<int>(inc.corner), solid, moving);
          }
        }
        if (nv > 0) {
          if (const Contact* c = contacts.vertices.active(s * nv + i))
            add_contact(acc, *c, 0, solid, moving);
        }
      }
      vc = acc.average();
    }
  });
}

std::size_t apply_response(ResponseMethod method, float dt_s, std::span<const VertexCorrection> corrections,
                           std::span<Vec3> v) {
  return parallel_fold(
      0, v.size(), 1024, std::size_t{0},
      [&](const ChunkRange& range, std::size_t corrected) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          const VertexCorrection& c = corrections[i];
          if (c.contributions == 0) continue;
          ++corrected;
          const Vec3 v_c = c.dp * (1.0f / dt_s);
          const Vec3& n = c.normal;
          const Vec3 vi = v[i] - c.surface_velocity;  // relative to the solid's surface
          // One split for both: v = v_n n + v_t. Proposed (and stable) keep only v_t, the baseline
          // adds v_n back, so the paper's response costs no more than the previous one.
          const float v_n = vi.dot(n);
          const Vec3 v_t = vi - v_n * n;
          // Coulomb friction: the normal impulse of this substep is |v_c|, so the tangential
          // velocity may change by at most mu |v_c| (static when it would stop, kinetic otherwise).
          const float vt_len = v_t.norm();
          const float max_change = c.friction * v_c.norm();
          const Vec3 kept = vt_len <= max_change ? Vec3::Zero() : Vec3(v_t * (1.0f - max_change / vt_len));
          const Vec3 response = kept + v_c + c.surface_velocity;
          v[i] = method == ResponseMethod::Baseline ? Vec3(response + v_n * n) : response;
        }
        return corrected;
      },
      std::plus<>());
}

}  // namespace drape
