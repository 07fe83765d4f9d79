// The self-contained experiment report: one HTML file with every image embedded as a data: PNG and
// every chart as inline SVG, so it can be mailed, archived or opened offline in any browser.
#pragma once

#include <filesystem>

namespace haze {

// Reads DIR/results.json (format "haze-results-1", see the results directory notes) and the images it
// names, and atomically writes DIR/report.html. Partial results are fine: pending and failed jobs,
// jobs without checkpoints, missing image files (drawn as placeholders) and absent references.
// Throws std::runtime_error naming results.json when it is missing, not JSON, or not in that format.
void WriteReport(const std::filesystem::path& results_dir);

}  // namespace haze
