#include <drape/view/script.hpp>

#include <cmath>
#include <fstream>
#include <sstream>

namespace drape::view {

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
      std::size_t used = 0;
      try {
        c.frames = std::stoi(argument, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (argument.empty() || used != argument.size() || c.frames < 1)
        fail("step needs a positive number of frames, not '" + argument + "'");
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
          const bool all = name == "all";
          if (all || name == "contacts") c.overlay.contacts = true;
          if (all || name == "search") c.overlay.search = true;
          if (all || name == "penetration") c.overlay.penetration = true;
          if (all || name == "wireframe") c.overlay.wireframe = true;
          if (!all && name != "contacts" && name != "search" && name != "penetration" && name != "wireframe")
            fail("unknown overlay '" + name + "' (contacts, search, penetration, wireframe, all)");
        }
      }
    } else if (verb == "play") {
      c.kind = ScriptCommand::Kind::Play;
      std::size_t used = 0;
      try {
        c.seconds = std::stod(argument, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (argument.empty() || used != argument.size() || !(c.seconds > 0.0 && c.seconds <= 600.0))
        fail("play needs a number of seconds in (0, 600], not '" + argument + "'");
    } else if (verb == "drag") {
      c.kind = ScriptCommand::Kind::Drag;
      std::istringstream parts(argument);
      std::string part;
      int k = 0;
      for (; k < 4 && std::getline(parts, part, ','); ++k) {
        std::size_t used = 0;
        float value = 0.0f;
        try {
          value = std::stof(part, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (k == 3 || part.empty() || used != part.size() || !std::isfinite(value)) k = 4;
        else c.offset[k] = value;
      }
      if (k != 3) fail("drag needs an offset X,Y,Z in metres, not '" + argument + "'");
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
