// The smallest use of drape::core: drop a sheet onto a sphere and print where its centre rests.
// Built with the project and run as a test, so the README's example keeps compiling and working.
#include <drape/stepper.hpp>

#include <cstdio>

int main() {
  drape::GridSpec grid;
  grid.center = {0.0f, 0.35f, 0.0f};
  const drape::ClothMesh mesh = drape::make_grid(grid);
  const drape::ClothTopology topology = drape::build_topology(mesh);  // shared settings
  drape::ClothState state = drape::make_state(mesh, {}, {});          // per-instance state
  drape::StepSettings settings;                                       // dt, substeps, method, ...
  drape::release(state, drape::Vec3::Zero(), settings);
  std::vector<drape::Solid> solids{{"ball", {drape::Sphere{0.25f}, {}}, 0.5f}};
  drape::Stepper stepper(topology, solids, settings);
  for (int frame = 0; frame < 200; ++frame) stepper.frame(state);

  const float centre_y = state.x[topology.center_vertex].y();
  std::printf("centre of the sheet rests at y = %.4f m (sphere top at 0.25 m)\n", centre_y);
  return centre_y > 0.24f && centre_y < 0.26f ? 0 : 1;
}
