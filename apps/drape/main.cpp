// drape: the command line. Thin: each subcommand (commands.hpp) parses its options and calls the
// libraries. Exit codes: 0 success, 1 the work failed, 2 bad input (options, scene, output directory).
#include "commands.hpp"

#include <cstdio>

int main(int argc, char** argv) {
  CLI::App app{"drape: cloth simulation with stable, trembling-free SDF contact (sub-stepped XPBD)"};
  app.set_version_flag("--version", std::string("drape ") + DRAPE_VERSION);
  app.require_subcommand(1);

  int exit_code = drape::cli::kExitSuccess;
  drape::cli::add_run_command(app, exit_code);
  drape::cli::add_render_command(app, exit_code);
  drape::cli::add_compare_command(app, exit_code);
  drape::cli::add_sdf_command(app, exit_code);
  drape::cli::add_view_command(app, exit_code);
  drape::cli::add_bench_command(app, exit_code);
  drape::cli::add_drops_command(app, exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // One line, as every other refusal: CLI11's own report adds a second.
    std::fprintf(stderr, "drape: %s (see drape --help)\n", e.what());
    return drape::cli::kExitBadInput;
  }
  return exit_code;
}
