// `haze tables build|info|slice`: build multiple-scattering tables into
// files (or the cache), describe and verify a file, and image a slice of
// one. Exit codes: 0 success, 1 failure (I/O, corrupt file), 2 bad input
// (an invalid definition or option value).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace haze {

struct TablesArgs {
  CLI::App *group = nullptr, *build = nullptr, *info = nullptr, *slice = nullptr;

  // build
  double albedo = 0, g = 0;
  int order = 3;
  std::string source = "both";
  double extent = 20;
  int64_t photons = 1 << 20;
  uint64_t seed = 1;
  double tolerance = 0.01;
  int threads = 0;
  std::vector<int> grid;      // n_rho n_z n_cos n_phi; empty: the default grid
  std::string output;         // empty: the table cache
  std::vector<double> sweep;  // codec tolerances to report size against error for

  // info, slice
  std::string file;

  // slice
  double cos_theta = 0, phi = 0;
  std::vector<int> size = {256, 256};
  double rho_max = 0;           // 0: the extent
  std::vector<double> z_range;  // empty: -extent .. extent
  double decades = 6;
  std::string image;
};

/// Adds the `tables` subcommand group to `app`, parsing into `args`.
void AddTablesCommand(CLI::App& app, TablesArgs& args);

/// Runs the selected `tables` subcommand; returns the exit code. Errors are
/// logged, not thrown.
int RunTablesCommand(const TablesArgs& args, bool quiet);

}  // namespace haze
