#pragma once
// Each subcommand of `drape` lives in its own file and registers itself on the application.
// A command's callback runs it and stores its exit code in `exit_code`.
#include <drape/io/mesh_io.hpp>

#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>
#include <system_error>
#include <type_traits>

namespace drape::cli {

constexpr int kExitSuccess = 0;
constexpr int kExitFailure = 1;   ///< the work itself failed (e.g. the simulation went non-finite)
constexpr int kExitBadInput = 2;  ///< bad options, scene, mesh or output directory

/// A number of type T at least (or, if strict, above) `low`. CLI11's own PositiveNumber answers a
/// typo with the whole range of a double; this says what is expected in one short line.
template <class T>
CLI::Validator number_from(T low, bool strict) {
  const std::string bound = (strict ? "> " : ">= ") + std::to_string(low);
  const std::string what = std::string(std::is_integral_v<T> ? "an integer " : "a number ") + bound;
  return CLI::Validator(
      [low, strict, what](std::string& text) {
        T value{};
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        const bool ok = ec == std::errc() && end == text.data() + text.size() && std::isfinite(static_cast<double>(value)) &&
                        (strict ? value > low : value >= low);
        return ok ? std::string() : "expected " + what + ", got '" + text + "'";
      },
      std::is_integral_v<T> ? "INT" : "NUMBER");
}

/// Refuses a --json path that cannot be written before anything runs (io::check_writable), with
/// the option named.
inline void check_json_writable(const std::string& file) {
  try {
    io::check_writable(file);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("--json: ") + e.what());
  }
}

void add_run_command(CLI::App& app, int& exit_code);
void add_render_command(CLI::App& app, int& exit_code);
void add_compare_command(CLI::App& app, int& exit_code);
void add_sdf_command(CLI::App& app, int& exit_code);
void add_view_command(CLI::App& app, int& exit_code);
void add_bench_command(CLI::App& app, int& exit_code);
void add_drops_command(CLI::App& app, int& exit_code);

}  // namespace drape::cli
