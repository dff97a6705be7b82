// Soak test (not part of ctest: minutes long). The sphere and table scenes run for 10 minutes of
// simulated time each while random pokes kick patches of the cloth; after every frame the run
// guards check for NaN and blow-ups, the mechanical energy must stay below what it started with
// plus what the pokes put in, and the resident memory must not grow after the first minute.
//   build/release/tests/drape_soak [SIMULATED_MINUTES=10] [SEED=1]
#include <drape/io/run.hpp>
#include <drape/io/scene.hpp>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace {

namespace io = drape::io;
using drape::Vec3;

/// Resident set size in bytes (/proc/self/statm).
double resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double total_pages = 0, resident_pages = 0;
  statm >> total_pages >> resident_pages;
  return resident_pages * static_cast<double>(::sysconf(_SC_PAGE_SIZE));
}

/// Kinetic plus gravitational potential energy of the free vertices (J).
double energy(const drape::ClothState& s, const Vec3& gravity) {
  double e = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.inv_mass[i] <= 0.0f) continue;
    const double m = 1.0 / static_cast<double>(s.inv_mass[i]);
    e += m * (0.5 * static_cast<double>(s.v[i].squaredNorm()) - static_cast<double>(gravity.dot(s.x[i])));
  }
  return e;
}

constexpr int kPokeEveryFrames = 50;         // a poke every 0.5 s at dt = 0.01 s
constexpr float kPokeRadius = 0.1f;          // m: the patch a poke moves
constexpr double kMemoryGrowthLimit = 4e6;   // bytes past the first minute's resident size
constexpr double kEnergySlack = 1e-3;        // J: float rounding over hours of substeps

bool soak(const std::string& name, const std::vector<std::string>& overrides, int minutes, unsigned seed) {
  const int frames = minutes * 6000;
  std::vector<std::string> run = {"duration=null", "frames=" + std::to_string(frames)};
  run.insert(run.end(), overrides.begin(), overrides.end());
  const io::Scene scene = io::load_scene(std::string(DRAPE_SOURCE_DIR) + "/scenes/" + name + ".json", run);
  const drape::ClothTopology topology = drape::build_topology(scene.cloth);
  drape::ClothState state = drape::make_state(scene.cloth, scene.mass, scene.pins);
  drape::release(state, scene.initial_velocity, scene.step);
  drape::Stepper stepper(topology, scene.solids, scene.step);
  io::StateGuard guard(topology, scene.guards, &scene.step);

  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> vertex(0, state.size() - 1);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), strength(0.5f, 2.0f);
  const double start_energy = energy(state, scene.step.gravity);
  double injected = 0.0, highest = start_energy, memory_after_a_minute = 0.0;
  int pokes = 0;
  const auto wall = std::chrono::steady_clock::now();
  try {
    for (int frame = 1; frame <= frames; ++frame) {
      if (frame % kPokeEveryFrames == 0) {
        Vec3 direction(unit(rng), unit(rng), unit(rng));
        if (direction.squaredNorm() < 1e-6f) direction = Vec3::UnitY();
        const Vec3 kick = strength(rng) * direction.normalized();
        const Vec3 centre = state.x[vertex(rng)];
        const double before = energy(state, scene.step.gravity);
        for (std::size_t i = 0; i < state.size(); ++i)
          if (state.inv_mass[i] > 0.0f && (state.x[i] - centre).norm() < kPokeRadius) state.v[i] += kick;
        injected += energy(state, scene.step.gravity) - before;
        ++pokes;
      }
      stepper.frame(state);
      guard.check(state, frame, scene.step.dt, scene.source);
      const double e = energy(state, scene.step.gravity);
      highest = std::max(highest, e);
      if (e > start_energy + injected + kEnergySlack) {
        std::printf("%s: FAIL energy %.6g J at frame %d exceeds start %.6g J + pokes %.6g J\n", name.c_str(), e, frame,
                    start_energy, injected);
        return false;
      }
      if (frame == 6000) memory_after_a_minute = resident_bytes();
    }
  } catch (const std::exception& e) {
    std::printf("%s: FAIL %s\n", name.c_str(), e.what());
    return false;
  }
  const double growth = frames >= 6000 ? resident_bytes() - memory_after_a_minute : 0.0;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
  std::printf("%s: %d frames (%d min simulated) in %.1f s, %d pokes; energy max %.4g J <= %.4g J; "
              "resident memory grew %.0f bytes after the first minute\n",
              name.c_str(), frames, minutes, seconds, pokes, highest, start_energy + injected, growth);
  if (growth > kMemoryGrowthLimit) {
    std::printf("%s: FAIL memory grew by more than %.0f bytes\n", name.c_str(), kMemoryGrowthLimit);
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const int minutes = argc > 1 ? std::stoi(argv[1]) : 10;
  const auto seed = static_cast<unsigned>(argc > 2 ? std::stoul(argv[2]) : 1);
  bool ok = true;
  // The sphere scene has nothing under the sphere: a poke that knocks the sheet off would start a
  // free fall that the speed guard rightly stops after 10 s. A floor at the sphere's base keeps it.
  ok = soak("sphere",
            {R"(solids=[{"type": "sphere", "name": "sphere", "radius": 0.25, "friction": 0.5},
                        {"type": "plane", "name": "floor", "offset": -0.25, "friction": 0.5}])"},
            minutes, seed) &&
       ok;
  ok = soak("table", {}, minutes, seed) && ok;
  std::printf(ok ? "soak: passed\n" : "soak: FAILED\n");
  return ok ? 0 : 1;
}
