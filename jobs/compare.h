// `haze compare OLD NEW`: regression check between two results directories
// of the same manifest (nightly sweeps, CI). A job regressed when one of the
// chosen final metrics grew by more than the tolerance (relative), or when it
// finished in OLD but failed in NEW.
#pragma once

#include <string>
#include <vector>

namespace haze {

struct CompareOptions {
  std::string old_dir, new_dir;
  std::vector<std::string> metrics{"rel_mse"};  // keys of a layer's metrics (results.json)
  std::string layer = "color";
  double tolerance = 0.25;  // NEW may exceed OLD by this fraction
};

struct CompareOutcome {
  int compared = 0, regressed = 0, improved = 0, missing = 0;
  std::string table;  // human-readable, one line per job and metric
};

/// Throws std::runtime_error naming the file for unreadable results.
CompareOutcome CompareResults(const CompareOptions& options);

}  // namespace haze
