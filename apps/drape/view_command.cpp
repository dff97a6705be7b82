// `drape view`: a window (GLFW, OpenGL 3.3 core) that simulates a scene in real time and draws it
// with the renderer of `drape render`, with a Dear ImGui panel to switch the contact response and
// tune the step live. `--script FILE` drives it without a person (see drape/view/script.hpp).
#include "commands.hpp"

#include <drape/io/scene.hpp>
#include <drape/metrics.hpp>
#include <drape/render/renderer.hpp>
#include <drape/view/orbit.hpp>
#include <drape/view/overlay.hpp>
#include <drape/view/script.hpp>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <memory>
#include <optional>

namespace drape::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct ViewArgs {
  std::string scene, script, method;
  std::vector<std::string> overrides;
  std::optional<int> width, height;  ///< the window's size: by default kWindow, or kSoftwareWindow
};

/// Whole frames run per drawn frame at most: when the simulation is slower than real time it falls
/// behind instead of spending ever longer catching up.
constexpr int kMaxFramesPerDraw = 4;
/// How far from the mouse's ray a cloth vertex may be and still be grabbed (radians).
constexpr float kPickRadians = 0.015f;

/// Substeps of metrics the live plots show (the last 3 s at the default 5 substeps of 0.01 s).
constexpr std::size_t kPlotSamples = 1500;
/// Default window sizes: on a GPU, and with software OpenGL, where every pixel of the window costs
/// (the copy to the screen and the panel, whatever the render scale) and 60 frames/s needs fewer.
constexpr std::array<int, 2> kWindow{1280, 800}, kSoftwareWindow{800, 500};
/// The drawn frame rate the automatic render scale aims at, and the scale's range.
constexpr double kTargetFrameMs = 1000.0 / 62.0;  // a little above 60, so that the noise stays above it
constexpr float kMinRenderScale = 0.5f;
/// Drawn frames after a new renderer before the automatic scale trusts the times again (the
/// first ones compile shaders and upload the solids).
constexpr int kWarmUpFrames = 20;

/// Where the time of the last simulated frame went (the sum over its substeps).
struct FrameTimes {
  double total_s = 0, constraints_s = 0, search_s = 0, response_s = 0;
};

/// The scene's cloth and its stepper. Reset returns to the start and keeps the live settings.
class Simulation {
 public:
  explicit Simulation(io::Scene scene)
      : scene_(std::move(scene)), topology_(build_topology(scene_.cloth)), settings_(scene_.step) {
    for (const Solid& s : scene_.solids) friction_.push_back(s.friction);
    reset();
  }
  Simulation(const Simulation&) = delete;  // the stepper refers to topology_
  Simulation& operator=(const Simulation&) = delete;

  void reset() {
    if (stepper_) settings_ = stepper_->settings();
    state_ = make_state(scene_.cloth, scene_.mass, scene_.pins);
    release(state_, scene_.initial_velocity, settings_);
    stepper_ = std::make_unique<Stepper>(topology_, scene_.solids, settings_);
    for (std::size_t k = 0; k < friction_.size(); ++k) stepper_->set_friction(k, friction_[k]);
    // The recorder reads the stepper's solids (placed at each substep), so it is remade with it.
    recorder_ = std::make_unique<MetricsRecorder>(topology_, stepper_->solids(), settings_.gravity, scene_.metrics);
    recorder_->start(state_);
    jitter_.clear();
    penetration_.clear();
    grabbed_.reset();
    dragged_ = false;
    frames_ = 0;
  }

  /// Moves solid k to `offset` from where the scene put it, over the next frame (kinematically).
  void drag_solid(std::size_t k, const Vec3& offset) {
    stepper_->drag_solid(k, offset);
    dragged_ = true;
  }

  /// Holds vertex i at `target`: a temporary attachment that makes it kinematic (as a pin) while
  /// the mouse drags it, so its neighbours' constraints pull the rest of the cloth after it.
  void grab(std::size_t i, const Vec3& target) {
    if (grabbed_ && grabbed_->vertex != i) release_grab();
    if (!grabbed_) grabbed_ = Grab{i, state_.inv_mass[i]};
    state_.inv_mass[i] = 0.0f;
    state_.x[i] = target;
    state_.v[i] = Vec3::Zero();
  }
  void release_grab() {
    if (!grabbed_) return;
    state_.inv_mass[grabbed_->vertex] = grabbed_->inv_mass;
    grabbed_.reset();
  }

  void frame() {
    FrameTimes t;
    for (int k = 0; k < stepper_->settings().substeps; ++k) {
      t.total_s += substep();
      const SubstepStats& s = stepper_->last_substep();
      t.constraints_s += s.constraints_s;
      t.search_s += s.search_s;
      t.response_s += s.response_s;
    }
    times_ = t;
    ++frames_;
  }
  /// Returns the substep's wall time (s), without the metrics recorded after it.
  double substep() {
    const auto start = Clock::now();
    stepper_->substep(state_);
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    const SubstepMetrics m = recorder_->record(stepper_->time(), state_, stepper_->last_substep().corrected_vertices);
    push(jitter_, m.contact_normal_rms);
    push(penetration_, m.penetration);
    return seconds;
  }

  const io::Scene& scene() const { return scene_; }
  const ClothTopology& topology() const { return topology_; }
  const ClothState& state() const { return state_; }
  Stepper& stepper() { return *stepper_; }
  std::vector<float>& friction() { return friction_; }
  const FrameTimes& times() const { return times_; }
  long frames() const { return frames_; }
  /// Per substep, oldest first: the RMS normal motion of the vertices in contact (jitter_rms's
  /// samples) and the deepest penetration (m).
  const std::vector<float>& jitter() const { return jitter_; }
  const std::vector<float>& penetration() const { return penetration_; }
  bool solids_move() const {
    if (dragged_) return true;
    for (const Solid& s : scene_.solids)
      if (s.motion.moving()) return true;
    return false;
  }

 private:
  io::Scene scene_;
  ClothTopology topology_;
  StepSettings settings_;       ///< what the next reset starts with
  std::vector<float> friction_;  ///< live Coulomb coefficients, one per solid
  ClothState state_;
  std::unique_ptr<Stepper> stepper_;
  std::unique_ptr<MetricsRecorder> recorder_;
  std::vector<float> jitter_, penetration_;
  struct Grab {
    std::size_t vertex;
    float inv_mass;  ///< restored on release (a pinned vertex stays pinned)
  };
  std::optional<Grab> grabbed_;
  bool dragged_ = false;  ///< a solid was dragged since the reset: the solids are drawn anew each frame
  FrameTimes times_;
  long frames_ = 0;

  static void push(std::vector<float>& samples, float value) {
    if (samples.size() == kPlotSamples) samples.erase(samples.begin());
    samples.push_back(value);
  }
};

/// Key presses since the last drawn frame, in order. ImGui 1.86 only samples whether a key is down
/// once a frame, which loses a quick tap when the frame rate is low (software OpenGL).
struct KeyQueue {
  std::vector<int> pressed;
  static void callback(GLFWwindow* window, int key, int /*scancode*/, int action, int /*mods*/) {
    if (action == GLFW_PRESS || action == GLFW_REPEAT)
      static_cast<KeyQueue*>(glfwGetWindowUserPointer(window))->pressed.push_back(key);
  }
};

class Viewer {
 public:
  /// `overrides` apply to the scene file and its reloads, not to other files opened.
  Viewer(GLFWwindow* window, KeyQueue& keys, io::Scene scene, std::vector<std::string> overrides,
         std::deque<view::ScriptCommand> script)
      : window_(window), keys_(keys), overrides_(std::move(overrides)), script_(std::move(script)),
        playing_(script_.empty()) {
    open(std::move(scene), true);
  }

  /// Runs until the window closes or the script quits; returns the exit code.
  int run() {
    auto last = Clock::now();
    while (!glfwWindowShouldClose(window_) && !quit_) {
      glfwPollEvents();
      const auto now = Clock::now();
      const double wall_dt = std::chrono::duration<double>(now - last).count();
      last = now;
      frame_ms_ = smooth(frame_ms_, 1e3 * wall_dt);

      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      handle_input();
      try {
        if (!script_.empty()) run_script(wall_dt);
        else if (playing_) advance(wall_dt);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "drape view: %s\n", e.what());
        return kExitFailure;
      }
      if (quit_) break;
      const auto simulated = Clock::now();
      watch();
      draw();
      glfwSwapBuffers(window_);
      const double sim_ms = milliseconds(simulated - now), draw_ms = milliseconds(Clock::now() - simulated);
      sim_ms_ = smooth(sim_ms_, sim_ms);
      draw_ms_ = smooth(draw_ms_, draw_ms);
      if (play_) play_->add(sim_ms, draw_ms);
      adapt_render_scale();
    }
    return kExitSuccess;
  }

 private:
  GLFWwindow* window_;
  KeyQueue& keys_;
  std::vector<std::string> overrides_;
  std::unique_ptr<Simulation> sim_;
  /// Side by side: the same scene with another response, stepped with sim_ and drawn beside it
  /// (shifted by twin_offset_, solids and all; it simulates where sim_ does).
  std::unique_ptr<Simulation> twin_;
  ResponseMethod twin_method_ = ResponseMethod::Baseline;
  Vec3 twin_offset_ = Vec3::Zero();
  std::vector<Vec3> both_x_;            ///< scratch: the two cloths' positions, drawn as one mesh
  std::vector<Triangle> both_triangles_;
  std::filesystem::path file_;            ///< the scene file shown, watched for changes (empty: built-in)
  std::filesystem::file_time_type file_time_;
  Clock::time_point last_check_;
  std::array<char, 1024> path_field_{};  ///< the panel's "scene file" field
  std::string load_error_;               ///< why the last open or reload failed, shown in the panel
  std::deque<view::ScriptCommand> script_;
  int script_frames_left_ = 0;
  render::Aabb bounds_;
  view::OrbitCamera camera_{render::Camera{}};
  std::unique_ptr<render::Renderer> renderer_;
  std::optional<std::size_t> grab_vertex_;
  std::optional<float> grab_depth_;  ///< while dragging a vertex: its depth along the view, kept
  struct SolidDrag {
    std::size_t solid;
    Vec3 start_point;   ///< where the ray met the solid at the press
    float depth;        ///< of that point along the view, kept while dragging
    Vec3 start_offset;  ///< the solid's drag offset at the press
  };
  std::optional<SolidDrag> solid_drag_;
  bool playing_, quit_ = false, help_ = false;
  float speed_ = 1.0f;  ///< simulated seconds per wall second (slow motion below 1)
  double lag_s_ = 0;    ///< simulated time owed to the wall clock
  // Smoothed, so the numbers can be read: per drawn frame, in all, simulating and drawing (ms).
  double frame_ms_ = kTargetFrameMs, sim_ms_ = 0, draw_ms_ = kTargetFrameMs;
  view::OverlayOptions overlay_options_;
  view::OverlayCounts overlay_counts_;
  render::Overlay overlay_;
  const std::string gl_renderer_ = render::renderer_name();
  const bool software_ = render::software_rendering();
  bool soft_shadows_ = !software_;
  bool auto_scale_ = software_;  ///< a software rasterizer's cost goes with the pixels: fewer keep 60 frames/s
  float render_scale_ = 1.0f;    ///< of the window's resolution, for the 3D view (the panel stays sharp)
  int frames_drawn_ = 0;         ///< by the renderer in use
  /// A `play` command under way: it runs in real time until `end`, then reports the frame rate.
  struct PlayRun {
    Clock::time_point end;
    double seconds;
    long start_frame;
    long drawn = 0;
    double sim_ms = 0, draw_ms = 0;
    void add(double sim, double draw) {
      ++drawn;
      sim_ms += sim;
      draw_ms += draw;
    }
  };
  std::optional<PlayRun> play_;

  static double smooth(double average, double sample) { return 0.9 * average + 0.1 * sample; }
  static double milliseconds(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

  /// With the automatic render scale, the 3D view's resolution follows what drawing may take of a
  /// 60 frames/s budget once the simulation has had its share.
  void adapt_render_scale() {
    if (!auto_scale_ || ++frames_drawn_ < kWarmUpFrames) return;
    const double budget = std::max(4.0, kTargetFrameMs - sim_ms_);
    if (draw_ms_ > 1.1 * budget) render_scale_ = std::max(kMinRenderScale, 0.98f * render_scale_);
    else if (draw_ms_ < 0.95 * budget) render_scale_ = std::min(1.0f, 1.01f * render_scale_);
  }

  render::Quality quality() const {
    render::Quality q = software_ ? render::Quality::fast() : render::Quality{};
    q.soft_shadows = soft_shadows_;
    return q;
  }

  float aspect() const {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    return h > 0 ? static_cast<float>(w) / static_cast<float>(h) : 1.0f;
  }

  void set_method(ResponseMethod m) { sim_->stepper().settings().method = m; }

  /// Starts or stops the side-by-side twin; both then start over together, framed.
  void set_side_by_side(bool on) {
    twin_.reset();
    renderer_.reset();  // the solids are drawn once or twice
    sim_->reset();
    if (!on) {
      camera_ = view::OrbitCamera(render::frame_camera(bounds_, aspect()));
      return;
    }
    twin_ = std::make_unique<Simulation>(sim_->scene());
    // Beside the scene, along a direction that stays in every plane, so that both sheets lie on
    // the drawn ground or incline.
    Vec3 d = Vec3::UnitX();
    for (const Solid& solid : sim_->scene().solids)
      if (const auto* plane = std::get_if<Plane>(&solid.shape.geometry)) {
        const Vec3 n = solid.shape.transform.direction_to_world(plane->normal);
        if (std::abs(d.dot(n)) <= 0.1f) continue;
        const Vec3 across = n.cross(Vec3::UnitY());
        d = across.squaredNorm() > 1e-6f ? across.normalized() : Vec3::UnitX();
      }
    const Vec3 size = bounds_.max - bounds_.min;
    twin_offset_ = 1.2f * size.cwiseAbs().dot(d.cwiseAbs()) * d;
    camera_ = view::OrbitCamera(render::frame_camera(shown_region(), aspect()));
    const std::size_t n = sim_->state().size();
    both_triangles_ = sim_->topology().triangles;
    for (const Triangle& t : sim_->topology().triangles)
      both_triangles_.push_back({t[0] + static_cast<Index>(n), t[1] + static_cast<Index>(n), t[2] + static_cast<Index>(n)});
  }

  /// The twin follows every live setting but the response.
  void sync_twin() {
    if (!twin_) return;
    twin_->stepper().settings() = sim_->stepper().settings();
    twin_->stepper().settings().method = twin_method_;
    for (std::size_t k = 0; k < sim_->friction().size(); ++k) twin_->stepper().set_friction(k, sim_->friction()[k]);
  }
  void frame() {
    sync_twin();
    sim_->frame();
    if (twin_) twin_->frame();
  }
  void substep() {
    sync_twin();
    sim_->substep();
    if (twin_) twin_->substep();
  }
  void reset() {
    sim_->reset();
    if (twin_) twin_->reset();
  }
  /// Both sheets' solid k (the twin's is drawn shifted, but simulates where sim_'s does).
  void drag_solid(std::size_t k, const Vec3& offset) {
    sim_->drag_solid(k, offset);
    if (twin_) twin_->drag_solid(k, offset);
  }

  /// What is drawn of the cloth: sim_'s, or both side by side.
  render::ClothView cloth_view() {
    if (!twin_) return {sim_->state().x, sim_->topology().triangles};
    both_x_ = sim_->state().x;
    for (const Vec3& x : twin_->state().x) both_x_.push_back(x + twin_offset_);
    return {both_x_, both_triangles_};
  }

  /// The region shown: the scene, or the scene and its shifted twin.
  render::Aabb shown_region() const {
    render::Aabb region = bounds_;
    if (twin_) region.extend(render::Aabb{bounds_.min + twin_offset_, bounds_.max + twin_offset_});
    return region;
  }

  /// The solids as drawn, twice side by side (the ground once, over both).
  void upload_solids() {
    const render::Aabb region = shown_region();
    std::vector<render::DrawMesh> meshes = render::scene_meshes(sim_->stepper().solids(), region);
    if (twin_)
      for (std::size_t k = 0, count = meshes.size(); k < count; ++k)
        if (!meshes[k].gridded) {
          render::DrawMesh copy = meshes[k];
          for (Vec3& p : copy.positions) p += twin_offset_;
          meshes.push_back(std::move(copy));
        }
    renderer_->set_scene(meshes, region);
  }

  /// Simulates `scene` from its start, with the response chosen now; `reframe` points the camera at
  /// it (a different scene rather than a reload of this one).
  void open(io::Scene scene, bool reframe) {
    const std::optional<ResponseMethod> method =
        sim_ ? std::optional(sim_->stepper().settings().method) : std::nullopt;
    if (method) scene.step.method = *method;
    sim_ = std::make_unique<Simulation>(std::move(scene));
    twin_.reset();
    grab_vertex_.reset();  // its index was the old cloth's
    grab_depth_.reset();
    bounds_ = view::view_bounds(sim_->scene().solids, sim_->state().x);
    if (reframe) camera_ = view::OrbitCamera(render::frame_camera(bounds_, aspect()));
    renderer_.reset();  // the next draw uploads the new solids
    file_.clear();
    if (sim_->scene().source != "<built-in>") {
      file_ = sim_->scene().source;
      std::error_code ec;
      file_time_ = std::filesystem::last_write_time(file_, ec);
    }
    std::snprintf(path_field_.data(), path_field_.size(), "%s", file_.string().c_str());
    load_error_.clear();
  }

  /// Opens a scene file; on failure the current scene stays and the panel says why. Overrides from
  /// the command line apply to reloads of their scene only.
  void open_file(const std::filesystem::path& file, bool reload) {
    try {
      // The command line's overrides were written for its scene: another file is opened without.
      std::vector<std::string> overrides = reload ? overrides_ : std::vector<std::string>{};
      open(io::load_scene(file, overrides), !reload);
      overrides_ = std::move(overrides);
    } catch (const std::exception& e) {
      load_error_ = e.what();
    }
  }

  /// Reloads the scene when its file changed on disk (checked twice a second: a stat is cheap, but
  /// not free on network folders). A half-saved file fails to load and waits for the next save.
  void watch() {
    if (file_.empty() || Clock::now() - last_check_ < std::chrono::milliseconds(500)) return;
    last_check_ = Clock::now();
    std::error_code ec;
    const std::filesystem::file_time_type t = std::filesystem::last_write_time(file_, ec);
    if (ec || t == file_time_) return;
    file_time_ = t;
    open_file(file_, true);
  }

  /// One script command per drawn frame (and one frame of a `step` per drawn frame), so the window
  /// shows the scripted run as it goes.
  void run_script(double wall_dt) {
    if (script_frames_left_ > 0) {
      frame();
      if (--script_frames_left_ == 0) script_.pop_front();
      return;
    }
    if (play_) {
      if (Clock::now() < play_->end) {
        advance(wall_dt);
        return;
      }
      report_play();
      play_.reset();
      script_.pop_front();
      return;
    }
    const view::ScriptCommand& c = script_.front();
    switch (c.kind) {
      case view::ScriptCommand::Kind::Step: script_frames_left_ = c.frames; return;  // popped when done
      case view::ScriptCommand::Kind::Play:
        play_ = PlayRun{Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(c.seconds)),
                        c.seconds, sim_->frames()};
        lag_s_ = 0;
        return;  // popped when done
      case view::ScriptCommand::Kind::Overlay: overlay_options_ = c.overlay; break;
      case view::ScriptCommand::Kind::Drag: drag_first_solid(c.offset); break;
      case view::ScriptCommand::Kind::Method: set_method(c.method); break;
      case view::ScriptCommand::Kind::Side:
        twin_method_ = c.method;
        set_side_by_side(c.side_by_side);
        break;
      case view::ScriptCommand::Kind::Screenshot: screenshot(c.file); break;
      case view::ScriptCommand::Kind::Quit: quit_ = true; break;
    }
    script_.pop_front();
  }

  void screenshot(const std::filesystem::path& file) {
    ensure_renderer();
    if (!renderer_) throw std::runtime_error("screenshot " + file.string() + ": the window has no size");
    render::write_png(file, renderer_->render(cloth_view(), camera_.camera(), update_overlay()));
  }

  /// A script's `drag`: the first draggable solid, moved by `by` from where it is now.
  void drag_first_solid(const Vec3& by) {
    const std::vector<Solid>& solids = sim_->stepper().solids();
    for (std::size_t k = 0; k < solids.size(); ++k)
      if (view::draggable(solids[k])) {
        drag_solid(k, sim_->stepper().solid_drag(k) + by);
        return;
      }
    throw std::runtime_error("drag: the scene has no solid to drag (planes stay where they are)");
  }

  /// The frame rate of a `play`, on standard output: what the viewer manages on this machine.
  void report_play() const {
    const PlayRun& p = *play_;
    const double drawn = static_cast<double>(std::max(p.drawn, 1L));
    const long simulated = sim_->frames() - p.start_frame;
    std::printf(
        "drape view: played %.1f s: %.1f frames/s drawn (%.1f ms each: simulation %.1f, drawing %.1f), %ld frames "
        "simulated (%.2f x real time), %zu vertices, render scale %.2f, %s\n",
        p.seconds, static_cast<double>(p.drawn) / p.seconds, (p.sim_ms + p.draw_ms) / drawn, p.sim_ms / drawn,
        p.draw_ms / drawn, simulated, static_cast<double>(simulated) * sim_->stepper().settings().dt / p.seconds,
        sim_->state().size(), static_cast<double>(render_scale_), gl_renderer_.c_str());
    std::fflush(stdout);
  }

  /// Real time: whole frames of dt while the simulation lags the wall clock (scaled by speed_).
  void advance(double wall_dt) {
    lag_s_ += speed_ * wall_dt;
    const double dt = sim_->stepper().settings().dt;
    for (int n = 0; lag_s_ >= dt && n < kMaxFramesPerDraw; ++n) {
      frame();
      lag_s_ -= dt;
    }
    if (lag_s_ >= dt) lag_s_ = 0;  // too slow for real time: run behind rather than catch up
  }

  void handle_input() {
    const ImGuiIO& io = ImGui::GetIO();
    if (!io.WantCaptureKeyboard) {
      for (const int key : keys_.pressed) switch (key) {
          case GLFW_KEY_SPACE: playing_ = !playing_; break;
          case GLFW_KEY_RIGHT:
          case GLFW_KEY_PERIOD: step_frame(); break;
          case GLFW_KEY_S: step_substep(); break;
          case GLFW_KEY_R: reset(); break;
          case GLFW_KEY_B: set_side_by_side(!twin_); break;
          case GLFW_KEY_1: set_method(ResponseMethod::Baseline); break;
          case GLFW_KEY_2: set_method(ResponseMethod::Proposed); break;
          case GLFW_KEY_3: set_method(ResponseMethod::Stable); break;
          case GLFW_KEY_C: overlay_options_.contacts = !overlay_options_.contacts; break;
          case GLFW_KEY_T: overlay_options_.search = !overlay_options_.search; break;
          case GLFW_KEY_P: overlay_options_.penetration = !overlay_options_.penetration; break;
          case GLFW_KEY_W: overlay_options_.wireframe = !overlay_options_.wireframe; break;
          case GLFW_KEY_ESCAPE: quit_ = true; break;
          default: break;
        }
      for (const ImWchar ch : io.InputQueueCharacters)
        if (ch == '?' || ch == 'h') help_ = !help_;
    }
    keys_.pressed.clear();
    if (!io.MouseDown[ImGuiMouseButton_Left]) {
      if (grab_depth_) sim_->release_grab();
      grab_depth_.reset();
      solid_drag_.reset();
    }
    if (!io.WantCaptureMouse) {
      const float dx = io.MouseDelta.x, dy = io.MouseDelta.y;
      const render::Camera c = camera_.camera();
      const Vec3 forward = (c.target - c.eye).normalized();
      const Vec3 ray = camera_.ray(io.MousePos.x, io.MousePos.y, io.DisplaySize.x, io.DisplaySize.y);
      // Where the ray meets the plane through the view at `depth` in front of the eye.
      const auto at_depth = [&](float depth) -> Vec3 { return c.eye + (depth / ray.dot(forward)) * ray; };
      if (io.MouseClicked[ImGuiMouseButton_Left]) {
        // With shift, a press on a solid takes hold of it; otherwise a press on the cloth grabs its
        // vertex there; anywhere else it starts an orbit.
        if (io.KeyShift) {
          const float reach = 4.0f * (c.eye - c.target).norm();
          const std::vector<Solid>& solids = sim_->stepper().solids();
          std::optional<view::SolidHit> hit = view::pick_solid(solids, c.eye, ray, reach);
          if (twin_) {
            // The twin's solids are drawn shifted: the same ray from an eye shifted back meets them.
            const auto twin_hit = view::pick_solid(solids, c.eye - twin_offset_, ray, reach);
            if (twin_hit && (!hit || twin_hit->distance < hit->distance)) hit = twin_hit;
          }
          if (hit) {
            const Vec3 point = c.eye + hit->distance * ray;
            solid_drag_ = SolidDrag{hit->solid, point, (point - c.eye).dot(forward),
                                    sim_->stepper().solid_drag(hit->solid)};
          }
        } else {
          grab_vertex_ = view::pick_point(sim_->state().x, c.eye, ray, kPickRadians);
          if (grab_vertex_) grab_depth_ = (sim_->state().x[*grab_vertex_] - c.eye).dot(forward);
        }
      }
      if (solid_drag_) {
        const SolidDrag& d = *solid_drag_;
        drag_solid(d.solid, d.start_offset + at_depth(d.depth) - d.start_point);
      } else if (grab_depth_) {
        sim_->grab(*grab_vertex_, at_depth(*grab_depth_));
      } else if (io.MouseDown[ImGuiMouseButton_Left]) {
        camera_.orbit(dx, dy);
      }
      if (io.MouseDown[ImGuiMouseButton_Right] || io.MouseDown[ImGuiMouseButton_Middle])
        camera_.pan(dx, dy, io.DisplaySize.y);
      if (io.MouseWheel != 0.0f) camera_.zoom(io.MouseWheel);
    }
  }

  void step_frame() {
    playing_ = false;
    frame();
  }
  void step_substep() {
    playing_ = false;
    substep();
  }

  /// A renderer of the framebuffer's size (the renderer's viewport is fixed: a resize makes a new one).
  void ensure_renderer() {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    if (w <= 0 || h <= 0) {
      renderer_.reset();
      return;
    }
    if (!renderer_ || renderer_->width() != w || renderer_->height() != h) {
      renderer_ = std::make_unique<render::Renderer>(w, h, render::Palette{}, quality());
      frames_drawn_ = 0;
      upload_solids();
    } else if (sim_->solids_move()) {
      upload_solids();
    }
  }

  /// The overlays chosen, of the cloths as they are now; none when none is chosen.
  const render::Overlay* update_overlay() {
    if (!overlay_options_.any()) return nullptr;
    overlay_.clear();
    const float normal_length = 0.05f * bounds_.radius();
    overlay_counts_ = view::build_overlay(sim_->topology(), sim_->state().x, sim_->stepper().contacts(),
                                          sim_->stepper().solids(), overlay_options_, normal_length, Vec3::Zero(),
                                          overlay_);
    if (twin_)
      view::build_overlay(twin_->topology(), twin_->state().x, twin_->stepper().contacts(), twin_->stepper().solids(),
                          overlay_options_, normal_length, twin_offset_, overlay_);
    return &overlay_;
  }

  void draw() {
    ensure_renderer();
    if (renderer_) {
      const render::Overlay* overlay = update_overlay();
      if (render_scale_ < 1.0f) renderer_->draw_scaled(cloth_view(), camera_.camera(), overlay, render_scale_);
      else renderer_->draw(cloth_view(), camera_.camera(), overlay);
    }
    panel();
    if (help_) help();
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  }

  void panel() {
    ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
    ImGui::Begin("drape", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    const FrameTimes& t = sim_->times();
    ImGui::Text("%.0f frames/s: %.1f ms = simulating %.1f + drawing %.1f", 1e3 / frame_ms_, frame_ms_, sim_ms_,
                draw_ms_);
    ImGui::Text("a frame %.2f ms: constraints %.2f, search %.2f, response %.2f", 1e3 * t.total_s,
                1e3 * t.constraints_s, 1e3 * t.search_s, 1e3 * t.response_s);
    Stepper& stepper = sim_->stepper();
    ImGui::Text("t = %.2f s (frame %ld)%s", stepper.time(), sim_->frames(), script_.empty() ? "" : "  [script]");
    if (ImGui::Button(playing_ ? "Pause" : "Play")) playing_ = !playing_;
    ImGui::SameLine();
    if (ImGui::Button("Step frame")) step_frame();
    ImGui::SameLine();
    if (ImGui::Button("Step substep")) step_substep();
    ImGui::SameLine();
    if (ImGui::Button("Reset")) reset();
    ImGui::SliderFloat("speed", &speed_, 0.05f, 1.0f, "%.2f x real time");

    ImGui::Separator();
    StepSettings& s = stepper.settings();
    for (const ResponseMethod m : all_response_methods()) {
      const std::string name(to_string(m));
      if (ImGui::RadioButton(name.c_str(), s.method == m)) s.method = m;
      ImGui::SameLine();
    }
    ImGui::Text("(1, 2, 3)");
    bool side_by_side = twin_ != nullptr;
    if (ImGui::Checkbox("beside it (b):", &side_by_side)) set_side_by_side(side_by_side);
    for (const ResponseMethod m : all_response_methods()) {
      ImGui::SameLine();
      const std::string name = std::string(to_string(m)) + "##twin";
      if (ImGui::RadioButton(name.c_str(), twin_method_ == m)) twin_method_ = m;
    }
    // The sections below open on a click: closed, the panel leaves most of a small window to the
    // scene (and costs a software rasterizer less).
    if (ImGui::CollapsingHeader("step and contact settings")) step_settings();
    // Open from the start where the window leaves room for them beside the scene.
    ImGui::SetNextItemOpen(ImGui::GetIO().DisplaySize.x >= 1000.0f, ImGuiCond_FirstUseEver);
    if (ImGui::CollapsingHeader("plots")) {
      plot("jitter (m)", sim_->jitter());
      plot("penetration (m)", sim_->penetration());
    }
    if (ImGui::CollapsingHeader("overlays and rendering")) rendering_settings();
    if (ImGui::CollapsingHeader("scene file")) scene_file();
    // Outside the sections: a reload that failed says so whatever is open.
    if (!load_error_.empty()) ImGui::TextColored(ImVec4(1.0f, 0.4f, 0.3f, 1.0f), "%s", load_error_.c_str());
    ImGui::TextDisabled("? for the shortcuts");
    ImGui::End();
  }

  static constexpr ImGuiSliderFlags kLog = ImGuiSliderFlags_Logarithmic | ImGuiSliderFlags_NoRoundToFormat;

  /// A setting whose "auto" value the method resolves: a checkbox for auto, a slider for a given value.
  static void auto_setting(const char* name, const char* label, float& value, float automatic, float in_use, float least,
                           float most, const char* format = "%.2f") {
    bool is_auto = value == automatic;
    if (ImGui::Checkbox((std::string(name) + ": auto").c_str(), &is_auto)) value = is_auto ? automatic : in_use;
    if (is_auto) {  // the method's value, shown where the slider would be and greyed
      float shown = in_use;
      ImGui::BeginDisabled();
      ImGui::SliderFloat(label, &shown, least, most, format, kLog);
      ImGui::EndDisabled();
    } else {
      ImGui::SliderFloat(label, &value, least, most, format, kLog);
    }
  }

  void step_settings() {
    Stepper& stepper = sim_->stepper();
    StepSettings& s = stepper.settings();
    ImGui::SliderInt("substeps", &s.substeps, 1, 50);
    ImGui::SliderInt("iterations", &s.iterations, 1, 50);
    ImGui::SliderInt("hierarchy levels", &s.hierarchy_levels, StepSettings::kHierarchyAuto, 8,
                     s.hierarchy_levels == StepSettings::kHierarchyAuto ? "auto" : "%d");
    ImGui::SliderInt("hierarchy iterations", &s.hierarchy_iterations, 1, 8);
    ImGui::SliderFloat("stretch compliance (m/N)", &s.stretch_compliance, 0.0f, 1e-2f, "%.2e", kLog);
    ImGui::SliderFloat("bend compliance (m/N)", &s.bend_compliance, 0.0f, 1.0f, "%.2e", kLog);
    auto_setting("damping", "damping (1/s)", s.damping, StepSettings::kDampingAuto, s.damping_in_use(), 0.0f, 100.0f);
    auto_setting("hierarchy support", "hierarchy support (x mass)", s.hierarchy_support, StepSettings::kSupportAuto,
                 s.hierarchy_support_in_use(), 1.0f, 100.0f);
    auto_setting("tip depth", "tip depth (m)", s.tip_depth, StepSettings::kTipDepthAuto, s.tip_depth_in_use(), 0.0f,
                 0.01f, "%.4f");
    ImGui::SliderFloat("thickness (m)", &s.contact.thickness, 0.0f, 0.05f, "%.4f");
    ImGui::SliderInt("PGD iterations", &s.contact.descent_iterations, 1, 100);
    ImGui::SameLine();
    ImGui::Checkbox("warm start", &s.contact.warm_start);
    ImGui::SliderFloat3("gravity (m/s^2)", s.gravity.data(), -20.0f, 20.0f, "%.2f");
    std::vector<float>& friction = sim_->friction();
    for (std::size_t k = 0; k < friction.size(); ++k) {
      const std::string label = "friction: " + stepper.solids()[k].name + "##" + std::to_string(k);
      if (ImGui::SliderFloat(label.c_str(), &friction[k], 0.0f, 1.5f, "%.2f")) stepper.set_friction(k, friction[k]);
    }
  }

  void rendering_settings() {
    view::OverlayOptions& o = overlay_options_;
    ImGui::Checkbox("contacts (c)", &o.contacts);
    ImGui::SameLine();
    ImGui::Checkbox("search (t)", &o.search);
    ImGui::SameLine();
    ImGui::Checkbox("penetrating (p)", &o.penetration);
    ImGui::SameLine();
    ImGui::Checkbox("wireframe (w)", &o.wireframe);
    if (o.contacts)
      ImGui::TextDisabled("%zu contacts: on faces blue, edges magenta, vertices yellow", overlay_counts_.contacts);
    if (o.search)
      ImGui::TextDisabled("triangles: %zu culled, %zu searched (yellow), %zu found (green)", overlay_counts_.culled,
                          overlay_counts_.searched, overlay_counts_.found);
    if (o.penetration) ImGui::TextDisabled("%zu vertices inside a solid (red)", overlay_counts_.penetrating);
    ImGui::Checkbox("auto", &auto_scale_);
    ImGui::SameLine();
    ImGui::SliderFloat("render scale", &render_scale_, kMinRenderScale, 1.0f, "%.2f");
    ImGui::SameLine();
    if (ImGui::Checkbox("soft shadows", &soft_shadows_)) renderer_.reset();  // recompiled with them
    ImGui::TextDisabled("OpenGL: %s%s", gl_renderer_.c_str(), software_ ? " (software)" : "");
  }

  void scene_file() {
    ImGui::InputText("##scene", path_field_.data(), path_field_.size());
    ImGui::SameLine();
    if (ImGui::Button("Open")) open_file(path_field_.data(), false);
    ImGui::SameLine();
    ImGui::TextDisabled(file_.empty() ? "(built-in scene)" : "(reloads on change)");
  }

  /// The last kPlotSamples substeps of one metric, scaled to their maximum, the latest value on top.
  static void plot(const char* label, const std::vector<float>& samples) {
    const float latest = samples.empty() ? 0.0f : samples.back();
    const float top = samples.empty() ? 0.0f : *std::max_element(samples.begin(), samples.end());
    char overlay[64];
    std::snprintf(overlay, sizeof overlay, "now %.2e, max %.2e", static_cast<double>(latest), static_cast<double>(top));
    ImGui::PlotLines(label, samples.data(), static_cast<int>(samples.size()), 0, overlay, 0.0f,
                     top > 0.0f ? top : 1e-6f, ImVec2(300, 50));
  }

  void help() {
    ImGui::SetNextWindowPos(ImVec2(ImGui::GetIO().DisplaySize.x - 10, 10), ImGuiCond_Always, ImVec2(1, 0));
    ImGui::Begin("shortcuts", &help_, ImGuiWindowFlags_AlwaysAutoResize);
    constexpr const char* kShortcuts[][2] = {
        {"space", "play / pause"},       {"right or .", "step one frame"},  {"s", "step one substep"},
        {"r", "reset"},                  {"b", "side by side with another response"},                  {"1 2 3", "baseline / proposed / stable"},
        {"left drag", "orbit (on the cloth: pull it)"},          {"right or middle drag", "pan"}, {"wheel", "zoom"},
        {"shift + left drag", "move a solid (while playing: the cloth feels its velocity)"},
        {"c t p w", "overlays: contacts, search, penetrating, wireframe"},
        {"? or h", "this help"},         {"esc", "quit"}};
    for (const auto& [key, what] : kShortcuts) {
      ImGui::TextUnformatted(key);
      ImGui::SameLine(170);
      ImGui::TextUnformatted(what);
    }
    ImGui::End();
  }
};

void report_glfw_error(int /*code*/, const char* description) { std::fprintf(stderr, "drape view: GLFW: %s\n", description); }

int view_command(const ViewArgs& a) {
  io::Scene scene;
  std::deque<view::ScriptCommand> script;
  try {
    scene = a.scene.empty() ? io::load_builtin_scene(a.overrides) : io::load_scene(a.scene, a.overrides);
    if (!a.method.empty()) {
      const std::optional<ResponseMethod> m = parse_response_method(a.method);
      if (!m) throw std::invalid_argument("--method: unknown method '" + a.method + "' (baseline, proposed or stable)");
      scene.step.method = *m;
    }
    if (!a.script.empty()) {
      const std::vector<view::ScriptCommand> commands = view::load_script(a.script);
      script.assign(commands.begin(), commands.end());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape view: %s\n", e.what());
    return kExitBadInput;
  }

  // GLFW (X11) cannot start without a display; say so in one line rather than in GLFW's words.
  const char* display = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  const bool has_display = (display != nullptr && *display != '\0') || (wayland != nullptr && *wayland != '\0');
  if (!has_display || !glfwInit()) {
    std::fprintf(stderr, "drape view: no display available (set DISPLAY or run under xvfb-run)\n");
    return kExitBadInput;
  }
  glfwSetErrorCallback(report_glfw_error);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  const std::string title = "drape view: " + scene.name;
  GLFWwindow* window =
      glfwCreateWindow(a.width.value_or(kWindow[0]), a.height.value_or(kWindow[1]), title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    std::fprintf(stderr, "drape view: cannot open an OpenGL 3.3 core window (install libgl1-mesa-dri)\n");
    glfwTerminate();
    return kExitFailure;
  }
  glfwMakeContextCurrent(window);
  if (render::software_rendering() && !a.width && !a.height) {
    glfwSetWindowSize(window, kSoftwareWindow[0], kSoftwareWindow[1]);
    std::fprintf(stderr,
                 "drape view: software OpenGL (%s): a %d x %d window with cheaper shadows and an automatic render "
                 "scale, to keep near 60 frames/s (--width and --height choose another size)\n",
                 render::renderer_name().c_str(), kSoftwareWindow[0], kSoftwareWindow[1]);
  }
  glfwSwapInterval(script.empty() ? 1 : 0);  // a script runs as fast as it can

  // Before ImGui's backend installs its callbacks, which then chain to this one.
  KeyQueue keys;
  glfwSetWindowUserPointer(window, &keys);
  glfwSetKeyCallback(window, KeyQueue::callback);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini left in the user's folder
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int code = kExitSuccess;
  try {
    Viewer viewer(window, keys, std::move(scene), a.overrides, std::move(script));  // GL objects die before the context
    code = viewer.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drape view: %s\n", e.what());
    code = kExitFailure;
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return code;
}

}  // namespace

void add_view_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand("view", "Simulate a scene in real time in a window (play, tune, switch responses)");
  cmd->add_option("scene", args->scene, "Scene JSON file (default: the built-in scene)");
  cmd->add_option("--set", args->overrides, "Override a scene field: KEY=VALUE (dotted path), repeatable");
  cmd->add_option("--method,-m", args->method, "Contact response to start with: baseline, proposed or stable");
  cmd->add_option("--script", args->script,
                  "Commands, one a line: step N, method NAME, side NAME|off, screenshot FILE.png, overlay LIST|off, "
                  "play SECONDS, drag X,Y,Z, quit (drives the viewer)");
  cmd->add_option("--width", args->width, "Window width in pixels")->check(CLI::Range(64, 8192));
  cmd->add_option("--height", args->height, "Window height in pixels")->check(CLI::Range(64, 8192));
  cmd->final_callback([args, &exit_code] { exit_code = view_command(*args); });
}

}  // namespace drape::cli
