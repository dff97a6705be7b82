#include <drape/view/script.hpp>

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
    } else if (verb == "quit") {
      if (!argument.empty()) fail("quit takes no argument");
      c.kind = ScriptCommand::Kind::Quit;
    } else {
      fail("unknown command '" + verb + "' (step N, method NAME, side NAME|off, screenshot FILE, quit)");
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
