// Micro-benchmarks of the hot kernels: SDF and level-set samples, the deepest point of one triangle per solid
// type, one constraint pass, one whole substep, one contact search and one gather of corrections.
// Run: build/release/bench/drape_bench
#include <drape/level_set.hpp>
#include <drape/stepper.hpp>

#include <benchmark/benchmark.h>

#include <random>

using namespace drape;

namespace {

Shape shape_of(int kind) {
  switch (kind) {
    case 0: return {Plane{}, {}};
    case 1: return {Sphere{0.25f}, {}};
    case 2: return {Box{Vec3(0.3f, 0.05f, 0.3f)}, {}};
    case 3: return {Torus{0.3f, 0.1f}, {}};
    default: return {Cylinder{0.25f, 0.2f}, {}};
  }
}
const char* name_of(int kind) {
  static const char* names[] = {"plane", "sphere", "box", "torus", "cylinder"};
  return names[kind];
}

/// Cloth-sized triangles (about 3 cm) straddling the surface of the shape.
std::vector<std::array<Vec3, 3>> triangles_on(const Shape& shape, std::size_t count) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<std::array<Vec3, 3>> out;
  while (out.size() < count) {
    const Vec3 x(u(rng), u(rng), u(rng));
    const SdfSample s = shape.sample(x);
    const Vec3 c = x - s.phi * s.grad;
    out.push_back({c + 0.02f * Vec3(u(rng), u(rng), u(rng)), c + 0.02f * Vec3(u(rng), u(rng), u(rng)),
                   c + 0.02f * Vec3(u(rng), u(rng), u(rng))});
  }
  return out;
}

void BM_SdfSample(benchmark::State& state) {
  const Shape shape = shape_of(static_cast<int>(state.range(0)));
  state.SetLabel(name_of(static_cast<int>(state.range(0))));
  std::vector<Vec3> points;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  for (int i = 0; i < 1024; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(shape.sample(points[k++ & 1023]));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SdfSample)->DenseRange(0, 4);

/// The level set of a sphere of radius 0.25 sampled at 1/128 of its diameter, filled like one
/// built from a mesh (drape::io::build_level_set), so the bench needs no mesh or OpenVDB.
LevelSet sphere_level_set() {
  constexpr float voxel = 0.5f / 128.0f, band = 8.0f * voxel, radius = 0.25f;
  std::vector<LevelSetGrid::Brick> bricks;
  const int reach = static_cast<int>((radius + band) / voxel) / LevelSetGrid::kCells + 1;
  for (int bz = -reach; bz < reach; ++bz)
    for (int by = -reach; by < reach; ++by)
      for (int bx = -reach; bx < reach; ++bx) {
        LevelSetGrid::Brick b{LevelSetGrid::kCells * LevelSetGrid::Coord(bx, by, bz), {}};
        const Vec3 centre = voxel * (b.origin.cast<float>() + Vec3::Constant(0.5f * LevelSetGrid::kCells));
        if (centre.norm() - radius > band) continue;
        std::size_t k = 0;
        for (int z = 0; z < LevelSetGrid::kSide; ++z)
          for (int y = 0; y < LevelSetGrid::kSide; ++y)
            for (int x = 0; x < LevelSetGrid::kSide; ++x)
              b.samples[k++] = std::min(band, (voxel * (b.origin + LevelSetGrid::Coord(x, y, z)).cast<float>()).norm() - radius);
        bricks.push_back(b);
      }
  return {std::make_shared<const LevelSetGrid>(voxel, band, bricks), nullptr};
}

/// phi + grad of a level set near its surface (the contact search's samples), ns per sample.
void BM_LevelSetSample(benchmark::State& state) {
  const Shape shape{sphere_level_set(), {}};
  std::vector<Vec3> points;
  std::mt19937 rng(1);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::uniform_real_distribution<float> shell(0.24f, 0.27f);
  for (int i = 0; i < 1024; ++i) points.push_back(shell(rng) * Vec3(n(rng), n(rng), n(rng)).normalized());
  std::size_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(shape.sample(points[k++ & 1023]));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LevelSetSample);

void BM_DeepestPointOnTriangle(benchmark::State& state) {
  const Shape shape = shape_of(static_cast<int>(state.range(0)));
  const bool closed_form = state.range(1) != 0;
  state.SetLabel(std::string(name_of(static_cast<int>(state.range(0)))) + (closed_form ? " closed form" : " descent"));
  const auto tris = triangles_on(shape, 1024);
  ContactSettings settings;
  settings.closed_form = closed_form;
  std::size_t k = 0, iterations = 0;
  for (auto _ : state) {
    const auto& t = tris[k++ & 1023];
    const SurfacePoint p = deepest_point_on_triangle(shape, t[0], t[1], t[2], settings);
    iterations += static_cast<std::size_t>(p.iterations);
    benchmark::DoNotOptimize(p);
  }
  state.counters["descent_iterations"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DeepestPointOnTriangle)->Args({0, 1})->Args({0, 0})->Args({1, 1})->Args({1, 0})->Args({2, 0})->Args({3, 0});

struct SheetOnSphere {
  ClothMesh mesh;
  ClothTopology topology;
  ClothState state;
  StepSettings settings;
  std::vector<Solid> solids{{"ball", Shape{Sphere{0.25f}, {}}, 0.5f}};
  explicit SheetOnSphere(int n) {
    GridSpec spec;
    spec.columns = spec.rows = n;
    spec.center = Vec3(0, 0.26f, 0);
    mesh = make_grid(spec);
    topology = build_topology(mesh);
    state = make_state(mesh, {}, {});
  }
};

void BM_StretchPass(benchmark::State& state) {
  SheetOnSphere s(static_cast<int>(state.range(0)));
  std::vector<float> lambda(s.topology.stretch.constraints.size());
  PassScratch scratch;
  for (auto _ : state) {
    project_group(s.topology.stretch, s.state.p, s.state.inv_mass, 0.0f, 0.002f, lambda, scratch);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.topology.stretch.constraints.size()));
}
BENCHMARK(BM_StretchPass)->Arg(32)->Arg(64)->Arg(128);

// The stable response's coarse levels of the stretch solve, every level of an N x N sheet.
void BM_HierarchySolve(benchmark::State& state) {
  SheetOnSphere s(static_cast<int>(state.range(0)));
  HierarchySolver hierarchy(s.topology, StepSettings::kHierarchyAll, 2);
  for (auto _ : state) {
    hierarchy.solve(s.state.p, s.state.inv_mass);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.state.size()));
}
BENCHMARK(BM_HierarchySolve)->Arg(32)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

// The same with masses that change at every solve, as `stable`'s support makes them
// (support_inverse_masses): two sets of inverse masses in turn, so each solve weighs the levels.
void BM_HierarchySolveSupported(benchmark::State& state) {
  SheetOnSphere s(static_cast<int>(state.range(0)));
  HierarchySolver hierarchy(s.topology, StepSettings::kHierarchyAll, 2);
  std::vector<float> heavier(s.state.inv_mass);
  for (std::size_t i = 0; i < heavier.size(); i += 3) heavier[i] *= 0.2f;
  bool turn = false;
  for (auto _ : state) {
    hierarchy.solve(s.state.p, (turn = !turn) ? std::span<const float>(heavier) : s.state.inv_mass);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.state.size()));
}
BENCHMARK(BM_HierarchySolveSupported)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

// The damping's reduction (damping.hpp): the cloth's rigid motion, once per substep.
void BM_RigidMotion(benchmark::State& state) {
  SheetOnSphere s(static_cast<int>(state.range(0)));
  VertexMasses masses;  // as the stepper keeps them: worked out once
  for (auto _ : state) benchmark::DoNotOptimize(rigid_motion(s.state.x, s.state.v, masses.of(s.state.inv_mass)));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.state.size()));
}
BENCHMARK(BM_RigidMotion)->Arg(128)->Unit(benchmark::kMicrosecond);

void BM_Substep(benchmark::State& state) {
  SheetOnSphere s(static_cast<int>(state.range(0)));
  Stepper stepper(s.topology, s.solids, s.settings);
  for (int k = 0; k < 200; ++k) stepper.substep(s.state);  // let the sheet land first
  for (auto _ : state) stepper.substep(s.state);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.state.size()));
}
BENCHMARK(BM_Substep)->Arg(32)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

/// The sheet of SheetOnSphere after 300 substeps (0.6 s): landed and draped, with the contact set
/// a collision step meets in the scene's window; on the sphere, or on the same sphere as a level set.
struct LandedSheet : SheetOnSphere {
  explicit LandedSheet(int n, ResponseMethod method = ResponseMethod::Proposed, bool level_set = false)
      : SheetOnSphere(n) {
    settings.method = method;
    if (level_set) solids = {{"ball", Shape{sphere_level_set(), {}}, 0.5f}};
    Stepper stepper(topology, solids, settings);
    for (int k = 0; k < 300; ++k) stepper.substep(state);
    contacts = stepper.contacts();
    starts = stepper.carry().descent_starts;
  }
  ContactSet contacts;  ///< the last substep's search
  DescentStarts starts;  ///< the warm starts that search took: where the one before ended its descents
};

// One collision step's contact search over faces, edges and vertices of the landed sheet: against
// the sphere (its closed form, four elements at a time), and on a sheet landed on the same sphere
// as a level set (the projected descent), from the corners and centroids alone or with the warm
// starts the stepper's last search took (that search again, to the bit). Time per search; the
// counters are one search's element counts and its accepted descent iterations.
void BM_FindContacts(benchmark::State& state) {
  const int mode = static_cast<int>(state.range(1));  // 0 sphere, 1 level set cold, 2 level set warm
  const LandedSheet s(static_cast<int>(state.range(0)), ResponseMethod::Proposed, mode != 0);
  state.SetLabel(mode == 0 ? "sphere (closed form)" : mode == 1 ? "level set (descent, cold)" : "level set (descent, warm)");
  const DescentStarts* warm = mode == 2 ? &s.starts : nullptr;
  ContactSet set;
  SearchStats stats;
  for (auto _ : state)
    find_contacts(s.topology, s.state.x, s.state.inv_mass, s.solids, s.settings.contact, set, stats, warm);
  state.counters["culled"] = static_cast<double>(stats.culled);
  state.counters["searched"] = static_cast<double>(stats.searched);
  state.counters["in_contact"] = static_cast<double>(stats.in_contact);
  state.counters["iterations"] = static_cast<double>(stats.descent_iterations);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(stats.elements));
}
BENCHMARK(BM_FindContacts)
    ->Args({32, 0})
    ->Args({128, 0})
    ->Args({32, 1})
    ->Args({32, 2})
    ->Args({64, 1})
    ->Args({64, 2})
    ->Unit(benchmark::kMicrosecond);

// The response step's larger part on that contact set: every vertex's one averaged correction.
void BM_GatherCorrections(benchmark::State& state) {
  const LandedSheet s(static_cast<int>(state.range(0)));
  ContactSet set;
  SearchStats stats;
  find_contacts(s.topology, s.state.x, s.state.inv_mass, s.solids, s.settings.contact, set, stats);
  std::vector<VertexCorrection> corrections(s.state.size());
  for (auto _ : state) gather_corrections(s.topology, set, s.solids, corrections);
  std::size_t contributions = 0;
  for (const VertexCorrection& c : corrections) contributions += static_cast<std::size_t>(c.contributions);
  state.counters["contributions"] = static_cast<double>(contributions);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(contributions));
}
BENCHMARK(BM_GatherCorrections)->Arg(32)->Arg(128)->Unit(benchmark::kMicrosecond);

// The stable response's vertex contacts inside the solve (one pass), on the landed sheet's
// predicted positions and the contacts its last search found within the speculative margin: on
// the sphere alone (four vertices at a time) and with a second solid out of reach, which takes
// the general loop over the same contacts.
void BM_VertexContacts(benchmark::State& state) {
  const LandedSheet s(static_cast<int>(state.range(0)), ResponseMethod::Stable);
  const bool general = state.range(1) != 0;
  state.SetLabel(general ? "sphere and a far plane (general loop)" : "sphere alone (four lanes)");
  std::vector<Solid> solids = s.solids;
  ContactSet contacts = s.contacts;
  if (general) {
    solids.push_back({"far", Shape{Plane{}, {Vec3(0.0f, -50.0f, 0.0f), Quat::Identity(), 1.0f}}, 0.0f});
    contacts.solid_count = 2;
    contacts.vertices.resize(2 * s.state.size());  // the far plane's slots stay culled
  }
  const float h = s.settings.substep_dt();
  std::vector<Vec3> predicted(s.state.size()), p;
  for (std::size_t i = 0; i < predicted.size(); ++i)
    predicted[i] = s.state.x[i] + h * (s.state.v[i] + h * s.settings.gravity);
  ContactSet scratch;
  for (auto _ : state) {
    state.PauseTiming();
    p = predicted;
    scratch = contacts;
    state.ResumeTiming();
    project_vertex_contacts(p, s.state.x, s.state.inv_mass, solids, s.settings.contact.thickness, h, h, scratch);
  }
  std::size_t found = 0;
  for (std::size_t i = 0; i < s.state.size(); ++i) found += contacts.vertices.found(i);
  state.counters["found"] = static_cast<double>(found);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.state.size()));
}
BENCHMARK(BM_VertexContacts)->Args({128, 0})->Args({128, 1})->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
