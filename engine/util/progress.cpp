#include "engine/util/progress.h"

#include <unistd.h>

#include <cstdio>

#include <spdlog/spdlog.h>

namespace haze {

namespace {
std::string FormatSeconds(double s) {
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) / 60) % 60);
  }
  return buf;
}
}  // namespace

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

ProgressBar::~ProgressBar() {
  if (!finished_ && enabled_ && tty_) std::fputc('\n', stderr);
}

void ProgressBar::Update(double fraction, const std::string& detail) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  fraction = fraction < 0 ? 0 : (fraction > 1 ? 1 : fraction);
  const std::string eta = fraction > 0 ? FormatSeconds(elapsed * (1 - fraction) / fraction) : "?";
  if (tty_) {
    if (since_draw < 0.1 && fraction < 1) return;
    constexpr int kWidth = 30;
    const int filled = int(fraction * kWidth);
    std::string bar(size_t(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r%s [%s] %5.1f%%  %s  elapsed %s  eta %s\x1b[K", label_.c_str(), bar.c_str(),
                 100 * fraction, detail.c_str(), FormatSeconds(elapsed).c_str(), eta.c_str());
    std::fflush(stderr);
  } else {
    if (since_draw < 10) return;
    spdlog::info("{}: {:.1f}% {} (elapsed {}, eta {})", label_, 100 * fraction, detail,
                 FormatSeconds(elapsed), eta);
  }
  last_draw_ = now;
}

void ProgressBar::Finish(const std::string& detail) {
  if (!enabled_ || finished_) return;
  finished_ = true;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_) {
    std::fprintf(stderr, "\r%s done: %s in %s\x1b[K\n", label_.c_str(), detail.c_str(),
                 FormatSeconds(elapsed).c_str());
  } else {
    spdlog::info("{} done: {} in {}", label_, detail, FormatSeconds(elapsed));
  }
}

}  // namespace haze
