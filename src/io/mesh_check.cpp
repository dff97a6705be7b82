#include <drape/io/mesh_check.hpp>
#include <drape/io/mesh_io.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <system_error>
#include <utility>

namespace drape::io {

namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& message) {
  throw MeshError(file.string() + ": " + message);
}

[[noreturn]] void fail_at(const std::filesystem::path& file, std::size_t line, const std::string& message) {
  throw MeshError(file.string() + ":" + std::to_string(line) + ": " + message);
}

std::string show(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", x);
  return text;
}

void warn(std::vector<std::string>* warnings, const std::filesystem::path& file, const std::string& message) {
  if (warnings) warnings->push_back(file.string() + ": " + message);
}

/// Every byte a text OBJ may hold: printable ASCII, UTF-8 (comments, names) and the usual spaces.
bool is_text(unsigned char c) { return c >= 0x20 ? c != 0x7f : c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/// OBJ faces store their corner count in an unsigned char (tinyobjloader).
constexpr std::size_t kMaxCorners = 255;

/// One line of text split at spaces and tabs.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : rest_(line) {}
  std::string_view next() {
    rest_.remove_prefix(std::min(rest_.find_first_not_of(" \t\r\f\v"), rest_.size()));
    const std::size_t length = std::min(rest_.find_first_of(" \t\r\f\v"), rest_.size());
    const std::string_view token = rest_.substr(0, length);
    rest_.remove_prefix(length);
    return token;
  }

 private:
  std::string_view rest_;
};

}  // namespace

void check_obj_text(const std::filesystem::path& file, std::string_view text) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) fail(file, "the file is empty");
  std::size_t line_number = 0;
  while (!text.empty()) {
    ++line_number;
    const std::size_t end = text.find('\n');
    const std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    // A file cut off mid-write ends without a newline, usually inside a statement: say so when that
    // last line is the one at fault.
    const std::string truncated = end == std::string_view::npos ? " (the file ends inside this line: truncated?)" : "";
    auto fault = [&](const std::string& message) { fail_at(file, line_number, message + truncated); };

    for (const char c : line) {
      const auto byte = static_cast<unsigned char>(c);
      if (!is_text(byte)) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", byte);
        fail_at(file, line_number, std::string("binary data (byte ") + hex + "): not a text OBJ file");
      }
    }

    Tokens tokens(line);
    const std::string_view keyword = tokens.next();
    if (keyword == "v") {
      for (int axis = 0; axis < 3; ++axis) {
        const std::string_view token = tokens.next();
        if (token.empty()) fault("a vertex needs three coordinates");
        double value = 0.0;
        const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
        const bool number = ec != std::errc::invalid_argument && ptr == token.data() + token.size();
        std::string quoted = "'";  // appended rather than "'" + ..., which trips GCC 12's -Wrestrict
        quoted.append(token) += '\'';
        if (!number) fault("vertex coordinate " + quoted + " is not a number");
        if (ec == std::errc::result_out_of_range || !std::isfinite(value) ||
            std::abs(value) > std::numeric_limits<float>::max())
          fault("vertex coordinate " + quoted + " is not a finite float");
        if (std::abs(value) > kMaxCoordinate)
          fault("vertex coordinate " + quoted + " is beyond +-" + show(kMaxCoordinate) +
                ": too large for float32 positions (use the scene's scale instead)");
      }
    } else if (keyword == "f") {
      std::size_t corners = 0;
      while (!tokens.next().empty()) ++corners;
      if (corners < 3) fault("a face needs at least three vertices, got " + std::to_string(corners));
      if (corners > kMaxCorners)
        fault("a face has " + std::to_string(corners) + " vertices; at most " + std::to_string(kMaxCorners) +
              " are supported");
    }
  }
}

ClothMesh check_mesh(ClothMesh mesh, const std::filesystem::path& file, std::vector<std::string>* warnings) {
  std::vector<Vec3>& x = mesh.positions;
  std::vector<Triangle>& triangles = mesh.triangles;
  if (triangles.empty()) fail(file, "no faces");
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      const float c = x[i][axis];
      if (!std::isfinite(c)) fail(file, "vertex " + std::to_string(i + 1) + ": coordinate " + show(c) + " is not finite");
      if (std::abs(c) > kMaxCoordinate)
        fail(file, "vertex " + std::to_string(i + 1) + ": coordinate " + show(c) + " is beyond +-" + show(kMaxCoordinate));
    }
  }
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (const Index v : triangles[t])
      if (v >= x.size())
        fail(file, "triangle " + std::to_string(t + 1) + ": vertex index " + std::to_string(std::size_t{v} + 1) +
                       " is out of range (the mesh has " + std::to_string(x.size()) + " vertices)");

  // Weld: every vertex maps to the first vertex at exactly its position (compared as values, so
  // 0 and -0 are one position), and the vertices that merged away are removed.
  std::vector<Index> order(x.size());
  std::iota(order.begin(), order.end(), Index{0});
  auto less = [&x](Index a, Index b) {
    const std::array<float, 3> pa{x[a].x(), x[a].y(), x[a].z()}, pb{x[b].x(), x[b].y(), x[b].z()};
    return pa < pb || (pa == pb && a < b);
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<Index> representative(x.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    representative[order[k]] = k > 0 && x[order[k]] == x[order[k - 1]] ? representative[order[k - 1]] : order[k];
  std::vector<Index> renumber(x.size());
  std::size_t kept = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (representative[i] == i) {
      renumber[i] = static_cast<Index>(kept);
      x[kept++] = x[i];
    } else {
      renumber[i] = renumber[representative[i]];  // the representative comes first, so it is numbered
    }
  }
  if (const std::size_t welded = x.size() - kept) {
    warn(warnings, file, "welded " + std::to_string(welded) + " duplicate vertices (the mesh now has " +
                             std::to_string(kept) + "; vertex indices after the first duplicate shift down)");
    x.resize(kept);
    for (Triangle& t : triangles)
      for (Index& v : t) v = renumber[v];
  }

  // Drop zero-area triangles (also those that welding collapsed) and repeats of a triangle, in
  // either orientation: both add mass or constraints with no surface to carry them.
  std::map<std::array<Index, 3>, std::size_t> seen;
  std::vector<Triangle> clean;
  clean.reserve(triangles.size());
  std::size_t degenerate = 0, repeated = 0, first_degenerate = 0, first_repeated = 0;
  for (std::size_t k = 0; k < triangles.size(); ++k) {
    const Triangle& t = triangles[k];
    const Eigen::Vector3d a = x[t[0]].cast<double>(), b = x[t[1]].cast<double>(), c = x[t[2]].cast<double>();
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    // Zero area to float precision: twice the area below float epsilon times the longest edge squared.
    if (!((b - a).cross(c - a).norm() > std::numeric_limits<float>::epsilon() * longest)) {
      if (degenerate++ == 0) first_degenerate = k + 1;
      continue;
    }
    std::array<Index, 3> key{t[0], t[1], t[2]};
    std::sort(key.begin(), key.end());
    if (!seen.emplace(key, k).second) {
      if (repeated++ == 0) first_repeated = k + 1;
      continue;
    }
    clean.push_back(t);
  }
  if (degenerate)
    warn(warnings, file, "dropped " + std::to_string(degenerate) + " zero-area triangles (the first is triangle " +
                             std::to_string(first_degenerate) + ")");
  if (repeated)
    warn(warnings, file, "dropped " + std::to_string(repeated) + " repeated triangles (the first is triangle " +
                             std::to_string(first_repeated) + ")");
  triangles = std::move(clean);
  if (triangles.empty()) fail(file, "no faces with a nonzero area");

  // Non-manifold: bending and contact normals assume each edge borders one or two triangles.
  std::map<std::pair<Index, Index>, int> edge_uses;
  for (const Triangle& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      const Index a = t[static_cast<std::size_t>(k)], b = t[static_cast<std::size_t>((k + 1) % 3)];
      if (++edge_uses[std::minmax(a, b)] == 3)
        fail(file, "the edge between vertices " + std::to_string(std::size_t{std::min(a, b)} + 1) + " and " +
                       std::to_string(std::size_t{std::max(a, b)} + 1) +
                       " is shared by more than two triangles (a non-manifold mesh)");
    }
  }
  return mesh;
}

}  // namespace drape::io
