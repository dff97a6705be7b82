// Uses one thing of each installed drape library: the built-in scene (io) run for a few frames
// (core), its bounds (render), a frame's file name (report), a viewer script (view).
#include <drape/io/scene.hpp>
#include <drape/render/geometry.hpp>
#include <drape/report/render_run.hpp>
#include <drape/stepper.hpp>
#include <drape/view/script.hpp>

#include <cstdio>

int main() {
  const drape::io::Scene scene = drape::io::load_builtin_scene({"cloth.resolution=8"});
  const drape::ClothTopology topology = drape::build_topology(scene.cloth);
  drape::ClothState state = drape::make_state(scene.cloth, scene.mass, scene.pins);
  drape::release(state, scene.initial_velocity, scene.step);
  drape::Stepper stepper(topology, scene.solids, scene.step);
  for (int frame = 0; frame < 10; ++frame) stepper.frame(state);
  const drape::render::Aabb bounds = drape::render::bounds_of(state.x);
  const auto script = drape::view::parse_script("step 1\nquit\n", "inline");
  std::printf("package user: %zu vertices, top at %.4f m after 0.1 s, %zu script commands, frame 7 is %s\n",
              state.size(), static_cast<double>(bounds.max.y()), script.size(), drape::report::frame_png_name(7).c_str());
  return script.size() == 2 && bounds.max.y() < scene.cloth.positions[0].y() ? 0 : 1;
}
