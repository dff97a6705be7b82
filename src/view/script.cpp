#include <drape/view/script.hpp>

#include <charconv>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>
#include <utility>

namespace drape::view {
namespace {

/// The number `text` spells, all of it, and finite; none otherwise.
template <class T>
std::optional<T> parse_number(std::string_view text) {
  T value{};
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc{} || end != text.data() + text.size()) return std::nullopt;
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(value)) return std::nullopt;
  return value;
}

/// The overlays by their script names (`all` sets every one).
constexpr std::pair<std::string_view, bool OverlayOptions::*> kOverlays[] = {
    {"contacts", &OverlayOptions::contacts},
    {"search", &OverlayOptions::search},
    {"penetration", &OverlayOptions::penetration},
    {"wireframe", &OverlayOptions::wireframe}};

/// "X,Y,Z": three numbers, nothing else.
std::optional<Vec3> parse_vec3(const std::string& text) {
  Vec3 v;
  std::istringstream parts(text);
  int k = 0;
  for (std::string part; std::getline(parts, part, ',');) {
    const std::optional<float> x = parse_number<float>(part);
    if (k == 3 || !x) return std::nullopt;
    v[k++] = *x;
  }
  if (k != 3 || text.back() == ',') return std::nullopt;
  return v;
}

}  // namespace

std::vector<ScriptCommand> parse_script(const std::string& text, const std::string& source) {
  std::vector<ScriptCommand> commands;
  std::istringstream lines(text);
  int number = 0;
  for (std::string line; std::getline(lines, line);) {
    ++number;
    const auto fail = [&](const std::string& message) {
      throw ScriptError(source + ":" + std::to_string(number) + ": " + message);
    };
    std::istringstream words(line);
    std::string verb, argument, extra;
    if (!(words >> verb) || verb.front() == '#') continue;
    words >> argument;
    if (words >> extra) fail("unexpected '" + extra + "' after " + verb + " " + argument);
    ScriptCommand c;
    if (verb == "step") {
      c.kind = ScriptCommand::Kind::Step;
      const std::optional<int> frames = parse_number<int>(argument);
      if (!frames || *frames < 1) fail("step needs a positive number of frames, not '" + argument + "'");
      c.frames = *frames;
    } else if (verb == "method") {
      c.kind = ScriptCommand::Kind::Method;
      const std::optional<ResponseMethod> m = parse_response_method(argument);
      if (!m) fail("unknown method '" + argument + "' (baseline, proposed or stable)");
      c.method = *m;
    } else if (verb == "side") {
      c.kind = ScriptCommand::Kind::Side;
      c.side_by_side = argument != "off";
      if (c.side_by_side) {
        const std::optional<ResponseMethod> m = parse_response_method(argument);
        if (!m) fail("side needs a method (baseline, proposed or stable) or off, not '" + argument + "'");
        c.method = *m;
      }
    } else if (verb == "screenshot") {
      c.kind = ScriptCommand::Kind::Screenshot;
      if (argument.empty()) fail("screenshot needs a file name");
      c.file = argument;
    } else if (verb == "overlay") {
      c.kind = ScriptCommand::Kind::Overlay;
      if (argument.empty()) fail("overlay needs a list (contacts,search,penetration,wireframe or all) or off");
      if (argument != "off") {
        std::istringstream names(argument);
        for (std::string name; std::getline(names, name, ',');) {
          bool known = false;
          for (const auto& [overlay, option] : kOverlays)
            if (name == "all" || name == overlay) {
              c.overlay.*option = true;
              known = true;
            }
          if (!known) fail("unknown overlay '" + name + "' (contacts, search, penetration, wireframe, all)");
        }
      }
    } else if (verb == "play") {
      c.kind = ScriptCommand::Kind::Play;
      const std::optional<double> seconds = parse_number<double>(argument);
      if (!seconds || !(*seconds > 0.0 && *seconds <= 600.0))
        fail("play needs a number of seconds in (0, 600], not '" + argument + "'");
      c.seconds = *seconds;
    } else if (verb == "drag") {
      c.kind = ScriptCommand::Kind::Drag;
      const std::optional<Vec3> offset = parse_vec3(argument);
      if (!offset) fail("drag needs an offset X,Y,Z in metres, not '" + argument + "'");
      c.offset = *offset;
    } else if (verb == "quit") {
      if (!argument.empty()) fail("quit takes no argument");
      c.kind = ScriptCommand::Kind::Quit;
    } else {
      fail("unknown command '" + verb +
           "' (step N, method NAME, side NAME|off, screenshot FILE, overlay LIST|off, play SECONDS, drag X,Y,Z, quit)");
    }
    commands.push_back(std::move(c));
  }
  return commands;
}

std::vector<ScriptCommand> load_script(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ScriptError(file.string() + ": cannot read the script");
  std::stringstream text;
  text << in.rdbuf();
  return parse_script(text.str(), file.string());
}

}  // namespace drape::view
