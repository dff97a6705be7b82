// Checkpoints of unfinished runs (DIR/checkpoint.bin) and resuming from them.
#include <drape/io/mesh_io.hpp>
#include <drape/io/run.hpp>

#include <cstring>
#include <fstream>
#include <iterator>
#include <type_traits>

namespace drape::io {
namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'d', 'r', 'a', 'p', 'e', 'c', 'k', 'p'};
/// Bumped whenever the layout changes: a checkpoint of another version is refused, never misread.
// 2: the stepper's carry-over; 3: its previous clearance; 4: the search's descended and tips counts;
// 5: the descents' warm starts
constexpr std::uint32_t kVersion = 5;

class Writer {
 public:
  template <class T>
  void value(const T& v) {
    static_assert(std::is_arithmetic_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void vec3(const Vec3& v) {
    for (int axis = 0; axis < 3; ++axis) value(v[axis]);
  }
  template <class T>
  void values(const std::vector<T>& v) {
    value(std::uint64_t{v.size()});
    for (const T& x : v) {
      if constexpr (std::is_same_v<T, Vec3>)
        vec3(x);
      else
        value(x);
    }
  }
  void text(const std::string& s) {
    value(std::uint64_t{s.size()});
    bytes_ += s;
  }
  void search(const SearchStats& s) {
    for (const std::size_t n : {s.elements, s.culled, s.searched, s.in_contact, s.descent_iterations, s.descended, s.tips})
      value(std::uint64_t{n});
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

/// Reads what Writer wrote; any length that runs past the end is a corrupt file, never a read past it.
class Reader {
 public:
  Reader(std::string_view bytes, const fs::path& file) : rest_(bytes), file_(file) {}

  template <class T>
  T value() {
    static_assert(std::is_arithmetic_v<T>);
    T v{};
    take(&v, sizeof v);
    return v;
  }
  Vec3 vec3() {
    Vec3 v;
    for (int axis = 0; axis < 3; ++axis) v[axis] = value<float>();
    return v;
  }
  template <class T>
  std::vector<T> values() {
    const auto count = value<std::uint64_t>();
    constexpr std::size_t size = std::is_same_v<T, Vec3> ? 3 * sizeof(float) : sizeof(T);
    if (count > rest_.size() / size) corrupt();
    std::vector<T> v(static_cast<std::size_t>(count));
    for (T& x : v) {
      if constexpr (std::is_same_v<T, Vec3>)
        x = vec3();
      else
        x = value<T>();
    }
    return v;
  }
  std::string text() {
    const auto size = value<std::uint64_t>();
    if (size > rest_.size()) corrupt();
    std::string s(rest_.substr(0, static_cast<std::size_t>(size)));
    rest_.remove_prefix(static_cast<std::size_t>(size));
    return s;
  }
  SearchStats search() {
    SearchStats s;
    for (std::size_t* n : {&s.elements, &s.culled, &s.searched, &s.in_contact, &s.descent_iterations, &s.descended, &s.tips})
      *n = static_cast<std::size_t>(value<std::uint64_t>());
    return s;
  }
  void take(void* out, std::size_t size) {
    if (rest_.size() < size) corrupt();
    std::memcpy(out, rest_.data(), size);
    rest_.remove_prefix(size);
  }
  bool done() const { return rest_.empty(); }
  [[noreturn]] void corrupt() const { throw RunError(file_.string() + ": truncated or corrupt checkpoint"); }

 private:
  std::string_view rest_;
  const fs::path& file_;
};

std::string read_bytes(const fs::path& file, const std::string& missing) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw RunError(file.string() + ": " + missing);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RunError(file.string() + ": cannot open the file");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

std::uint64_t content_hash(std::string_view text) {
  std::uint64_t hash = 14695981039346656037ull;
  for (const char c : text) hash = (hash ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return hash;
}

void write_checkpoint(const fs::path& file, const Checkpoint& c) {
  Writer w;
  w.text(std::string(kMagic, sizeof kMagic));
  w.value(kVersion);
  w.value(c.frame);
  w.values(c.x);
  w.values(c.v);
  w.value(c.stepper.time);
  w.value(c.stepper.vertex_margin);
  w.values(c.stepper.previous_clearance);
  w.values(c.stepper.descent_starts.faces);
  w.values(c.stepper.descent_starts.edges);
  const MetricsRecorder::Progress& m = c.metrics;
  w.values(m.previous_x);
  w.values(m.previous_phi);
  w.values(m.phi_mean);
  w.values(m.phi_m2);
  w.values(m.always_in_contact);
  w.value(std::uint64_t{m.window_samples});
  w.value(m.jitter_sum_sq);
  w.value(m.normal_speed_sum_sq);
  w.value(std::uint64_t{m.jitter_count});
  w.value(m.max_penetration);
  w.value(m.max_strain);
  w.vec3(m.centroid0);
  w.values(m.slide_t);
  w.values(m.slide_s);
  w.value(c.last_strain);
  w.value(c.strain_growth);
  w.value(c.csv_bytes);
  for (const double s : {c.predict_s, c.constraints_s, c.search_s, c.response_s}) w.value(s);
  w.search(c.search);
  w.value(c.scene_hash);
  w.text(c.source);
  w.text(c.base_dir);
  write_file_atomic(file, w.bytes());
}

Checkpoint read_checkpoint(const fs::path& file) {
  const std::string bytes = read_bytes(file, "no checkpoint (the run finished, or stopped before its first checkpoint)");
  Reader r(bytes, file);
  if (r.text() != std::string(kMagic, sizeof kMagic)) throw RunError(file.string() + ": not a drape checkpoint");
  if (const auto version = r.value<std::uint32_t>(); version != kVersion)
    throw RunError(file.string() + ": checkpoint version " + std::to_string(version) + ", this drape reads version " +
                   std::to_string(kVersion));
  Checkpoint c;
  c.frame = r.value<int>();
  c.x = r.values<Vec3>();
  c.v = r.values<Vec3>();
  c.stepper.time = r.value<double>();
  c.stepper.vertex_margin = r.value<float>();
  c.stepper.previous_clearance = r.values<float>();
  c.stepper.descent_starts.faces = r.values<Vec3>();
  c.stepper.descent_starts.edges = r.values<Vec3>();
  MetricsRecorder::Progress& m = c.metrics;
  m.previous_x = r.values<Vec3>();
  m.previous_phi = r.values<float>();
  m.phi_mean = r.values<double>();
  m.phi_m2 = r.values<double>();
  m.always_in_contact = r.values<char>();
  m.window_samples = static_cast<std::size_t>(r.value<std::uint64_t>());
  m.jitter_sum_sq = r.value<double>();
  m.normal_speed_sum_sq = r.value<double>();
  m.jitter_count = static_cast<std::size_t>(r.value<std::uint64_t>());
  m.max_penetration = r.value<float>();
  m.max_strain = r.value<float>();
  m.centroid0 = r.vec3();
  m.slide_t = r.values<double>();
  m.slide_s = r.values<double>();
  c.last_strain = r.value<float>();
  c.strain_growth = r.value<int>();
  c.csv_bytes = r.value<std::uint64_t>();
  for (double* s : {&c.predict_s, &c.constraints_s, &c.search_s, &c.response_s}) *s = r.value<double>();
  c.search = r.search();
  c.scene_hash = r.value<std::uint64_t>();
  c.source = r.text();
  c.base_dir = r.text();
  if (!r.done()) r.corrupt();
  return c;
}

ResumePoint prepare_resume(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw RunError(dir.string() + ": no such run directory");
  ResumePoint point;
  Checkpoint& c = point.checkpoint;
  c = read_checkpoint(dir / "checkpoint.bin");
  const fs::path scene_file = dir / "scene.json";
  const std::string text = read_bytes(scene_file, "missing: not a drape run directory");
  if (content_hash(text) != c.scene_hash)
    throw RunError(scene_file.string() + ": changed since the checkpoint was written; a resumed run must run the same scene");
  const nlohmann::json document = nlohmann::json::parse(text, nullptr, false);
  if (document.is_discarded()) throw RunError(scene_file.string() + ": not valid JSON");
  // Read as the original file was (its name, its folder for relative mesh paths), so the resumed
  // run is the same run.
  point.scene = parse_scene(document, c.source, c.base_dir);
  const Scene& s = point.scene;
  const std::size_t n = s.cloth.positions.size();
  const MetricsRecorder::Progress& m = c.metrics;
  if (c.x.size() != n || c.v.size() != n || m.previous_x.size() != n || m.previous_phi.size() != n ||
      m.phi_mean.size() != n || m.phi_m2.size() != n || m.always_in_contact.size() != n)
    throw RunError((dir / "checkpoint.bin").string() + ": holds " + std::to_string(c.x.size()) +
                   " vertices, the scene has " + std::to_string(n));
  if (c.frame < 1 || c.frame > s.frames)
    throw RunError((dir / "checkpoint.bin").string() + ": frame " + std::to_string(c.frame) + " is not in the run's 1.." +
                   std::to_string(s.frames));
  return point;
}

}  // namespace drape::io
