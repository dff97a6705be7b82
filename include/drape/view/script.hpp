#pragma once
// The scripted input of `drape view --script FILE`: one command a line, so that a test (or a demo)
// can drive the viewer without a person at the mouse.
//   step N             advance N frames (the simulation runs only as the script says while it lasts)
//   method NAME        switch the contact response (baseline, proposed, stable)
//   side NAME | off    run a second sheet beside the first with response NAME, or stop it
//   screenshot FILE    write the scene as drawn now to a PNG file
//   overlay LIST | off show the overlays of LIST, comma-separated: contacts, search, penetration,
//                      wireframe (or all), and hide the others
//   play SECONDS       run in real time for SECONDS of wall time, then print the frame rate
//   drag X,Y,Z         move the first solid that is not a plane by (X, Y, Z) m over one frame
//   quit               close the viewer (exit 0)
// Blank lines and lines starting with '#' are skipped.
#include <drape/contact_response.hpp>
#include <drape/view/overlay.hpp>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace drape::view {

/// A script that cannot be run; what() is one line, "FILE:LINE: MESSAGE".
class ScriptError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ScriptCommand {
  enum class Kind { Step, Method, Side, Screenshot, Overlay, Play, Drag, Quit } kind = Kind::Quit;
  int frames = 0;                       ///< Step
  double seconds = 0;                   ///< Play
  OverlayOptions overlay;               ///< Overlay
  Vec3 offset = Vec3::Zero();           ///< Drag
  ResponseMethod method = ResponseMethod::Proposed;  ///< Method, Side
  bool side_by_side = false;            ///< Side: on (with `method`) or off
  std::filesystem::path file;           ///< Screenshot
};

/// Parses script text; `source` names it in errors. Throws ScriptError.
std::vector<ScriptCommand> parse_script(const std::string& text, const std::string& source);
/// Reads and parses a script file. Throws ScriptError (also when the file cannot be read).
std::vector<ScriptCommand> load_script(const std::filesystem::path& file);

}  // namespace drape::view
