#pragma once
// The cloth model. Shared settings (ClothTopology: triangles, edges, constraint lists with rest
// values, vertex adjacency) are built once and never change during a run; per-instance state
// (ClothState: positions, velocities, inverse masses) is what the stepper advances. Several
// instances can share one topology, as Jolt keeps SoftBodySharedSettings apart from its motion state.
#include <drape/math.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace drape {

using Triangle = std::array<Index, 3>;
using Edge = std::array<Index, 2>;

/// A triangle mesh as given: the input of the topology builder.
struct ClothMesh {
  std::vector<Vec3> positions;
  std::vector<Triangle> triangles;
  int grid_columns = 0;  ///< vertices per row when the mesh is a grid (0 otherwise): pin regions use it
  int grid_rows = 0;
};

/// A rectangular sheet: `columns` x `rows` vertices spanning `size` in the local xz plane (normal +y),
/// rotated by `rotation` and centred at `center`. Diagonals alternate, so the sheet has no handedness.
struct GridSpec {
  Vec2 size = Vec2(1.0f, 1.0f);
  int columns = 32;
  int rows = 32;
  Vec3 center = Vec3::Zero();
  Quat rotation = Quat::Identity();
};
ClothMesh make_grid(const GridSpec& spec);

/// XPBD distance constraint between two vertices with its rest length.
struct DistanceConstraint {
  Index a, b;
  float rest;
};

/// Four constraints of one colour projected together in four lanes, their ends read and written
/// as whole blocks of 4 x stride consecutive vertices: lane k joins first + stride k and second +
/// stride k (of a constraint's two ends, `first` is the lower vertex). A block holds the lanes'
/// ends at every stride-th place; with stride 2 or 4 its other places are the other ends'
/// (`paired`: second = first + stride / 2, one block for both) or vertices no constraint of the
/// colour touches, so writing a block back changes nothing that any constraint of the colour, on
/// any thread, reads or writes but the lanes' own ends.
struct LaneQuad {
  Index at;  ///< the group's constraints at, at + 1, at + 2, at + 3 are the lanes'
  Index first, second;
  std::uint8_t stride;  ///< 1, 2 or 4
  bool paired;          ///< both ends in one block
};

/// Constraints of one kind, ordered by colour: constraints of one colour share no vertex, so each
/// colour is projected in parallel with the same result as sequential Gauss-Seidel. Within a colour
/// the constraints run along the rows (ordered by the step between their ends, then by their lower
/// end), a quad's four side by side, so a thread's share of a colour is a share of the rows.
struct ConstraintGroup {
  std::vector<DistanceConstraint> constraints;
  std::vector<std::size_t> colour_offsets;  ///< colour c is [offsets[c], offsets[c+1])
  std::vector<LaneQuad> quads;              ///< the colours' quads, colour by colour, in order of `at`
  std::vector<std::size_t> quad_offsets;    ///< colour c's quads are [quad_offsets[c], quad_offsets[c+1])
  std::size_t colour_count() const { return colour_offsets.empty() ? 0 : colour_offsets.size() - 1; }
  /// The constraints' rest lengths again, in their order, as colour_constraints builds them (a
  /// change of a constraint's rest must change both): a quad loads its four in one load, where
  /// its four 12-byte constraints spanned 48 bytes.
  std::vector<float> rests;
};

/// Colours the constraints (indices below vertex_count). A grid's fall into a few step classes
/// (same step between their ends, alternate bands of lower ends): each class is one colour's share,
/// and classes of one step share a colour where they touch no common vertex, so a colour's
/// constraints step along the rows. Other constraints are coloured greedily: each, in the given
/// order, takes the lowest colour used by neither of its vertices. Then each colour is ordered for
/// the four-lane pass: runs of four whose ends step through consecutive vertices by 1, 2 or 4
/// become quads (LaneQuad). The order within a colour changes no result.
ConstraintGroup colour_constraints(std::vector<DistanceConstraint> constraints, std::size_t vertex_count);

/// Where a vertex appears in an element: element index and corner (0..2 for faces, 0..1 for edges).
struct Incidence {
  Index element;
  Index corner;
};

/// Compressed rows: the incidences of vertex i are entries[offsets[i] .. offsets[i+1]).
struct VertexIncidence {
  std::vector<std::size_t> offsets;
  std::vector<Incidence> entries;
};

struct ClothTopology {
  std::size_t vertex_count = 0;
  std::vector<Triangle> triangles;
  std::vector<Edge> edges;  ///< unique undirected mesh edges
  std::vector<float> edge_rest;  ///< rest length of each edge
  /// The triangles of each edge: two inside the mesh; on its border the second is kNoFace (of a
  /// non-manifold edge, the first two).
  std::vector<std::array<Index, 2>> edge_faces;
  static constexpr Index kNoFace = ~Index{0};
  ConstraintGroup stretch;  ///< one distance constraint per mesh edge
  /// Bending as cross-edge distance: for two triangles sharing an edge, a soft distance constraint
  /// between the two vertices opposite that edge (as in Ten Minute Physics and Mueller et al. 2007).
  ConstraintGroup bending;
  VertexIncidence vertex_faces;
  VertexIncidence vertex_edges;
  Vec3 rest_center = Vec3::Zero();  ///< centroid of the rest positions
  Index center_vertex = 0;          ///< vertex nearest rest_center (METRICS.md centre_y)
  int grid_columns = 0;
  int grid_rows = 0;
};
ClothTopology build_topology(const ClothMesh& mesh);

/// Per-instance state. Velocities are those of the last substep, v = (p - x) / dt_s.
struct ClothState {
  std::vector<Vec3> x;         ///< positions at the end of the last substep
  std::vector<Vec3> v;         ///< velocities
  std::vector<Vec3> p;         ///< predicted positions (scratch of the substep)
  std::vector<float> inv_mass; ///< 0 for pinned vertices
  std::size_t size() const { return x.size(); }
};

/// How mass is given: a total (spread by area) or an area density in kg/m^2.
struct MassSpec {
  enum class Kind { TotalMass, AreaDensity } kind = Kind::TotalMass;
  float value = 0.1f;
};

/// Lumped vertex masses: each vertex carries a third of the area of its triangles.
std::vector<float> lumped_masses(const ClothMesh& mesh, const MassSpec& spec);

/// A state at rest at the mesh positions with the given masses; listed vertices are pinned.
ClothState make_state(const ClothMesh& mesh, const MassSpec& mass, const std::vector<Index>& pinned);

/// Vertex indices of a named region of a grid mesh: "corners", "corner:K" (K = 0..3, row-major),
/// "row:K" or "column:K" (K a number, "first" or "last"). Throws std::invalid_argument otherwise.
std::vector<Index> grid_region(const ClothMesh& mesh, const std::string& region);

}  // namespace drape
