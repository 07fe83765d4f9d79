// A one-line progress bar with rate and ETA on stderr. Quiet when stderr is
// not a terminal (CI logs, pipes) or when disabled; then it logs a line at
// most every few seconds instead, so long batch jobs still show life.
#pragma once

#include <chrono>
#include <string>

namespace haze {

class ProgressBar {
 public:
  /// total <= 0: unknown total (time budgets give fraction via Update's fraction).
  ProgressBar(std::string label, bool enabled);
  ~ProgressBar();

  /// fraction in [0, 1]; `detail` is shown after the bar (e.g. "12 passes").
  void Update(double fraction, const std::string& detail);
  void Finish(const std::string& detail);

 private:
  std::string label_;
  bool enabled_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace haze
