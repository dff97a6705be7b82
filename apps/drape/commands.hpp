#pragma once
// Each subcommand of `drape` lives in its own file and registers itself on the application.
// A command's callback runs it and stores its exit code in `exit_code`.
#include <CLI/CLI.hpp>

namespace drape::cli {

constexpr int kExitSuccess = 0;
constexpr int kExitFailure = 1;   ///< the work itself failed (e.g. the simulation went non-finite)
constexpr int kExitBadInput = 2;  ///< bad options, scene, mesh or output directory

void add_run_command(CLI::App& app, int& exit_code);
void add_render_command(CLI::App& app, int& exit_code);
void add_compare_command(CLI::App& app, int& exit_code);
void add_sdf_command(CLI::App& app, int& exit_code);
void add_view_command(CLI::App& app, int& exit_code);

}  // namespace drape::cli
