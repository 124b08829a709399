#include "common/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>

namespace qdfleet {

ProgressLine::ProgressLine() : tty_(isatty(STDERR_FILENO) != 0) {}

void ProgressLine::update(const std::string& line) {
  if (tty_) {
    std::string padded = line;
    if (padded.size() < last_width_) padded.append(last_width_ - padded.size(), ' ');
    std::cerr << "\r" << padded << std::flush;
    last_width_ = line.size();
    open_ = true;
  } else {
    std::cerr << line << "\n" << std::flush;
  }
}

void ProgressLine::finish() {
  if (tty_ && open_) std::cerr << "\n" << std::flush;
  open_ = false;
  last_width_ = 0;
}

std::string format_count(double n) {
  char buf[32];
  const double a = std::fabs(n);
  if (a >= 1e9) std::snprintf(buf, sizeof buf, "%.2fG", n / 1e9);
  else if (a >= 1e6) std::snprintf(buf, sizeof buf, "%.2fM", n / 1e6);
  else if (a >= 1e4) std::snprintf(buf, sizeof buf, "%.1fk", n / 1e3);
  else std::snprintf(buf, sizeof buf, "%.0f", n);
  return buf;
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char buf[32];
  const long s = static_cast<long>(std::lround(seconds));
  if (s < 60) std::snprintf(buf, sizeof buf, "%lds", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s % 3600) / 60);
  return buf;
}

void RateLimitedLog::warn(const std::string& key, const std::string& message) {
  Entry& e = entries_[key];
  const auto now = std::chrono::steady_clock::now();
  if (e.seen && std::chrono::duration<double>(now - e.last).count() < period_s_) {
    ++e.suppressed;
    return;
  }
  std::cerr << "warning: " << message;
  if (e.suppressed > 0) std::cerr << " (" << e.suppressed << " similar suppressed)";
  std::cerr << "\n";
  e.seen = true;
  e.last = now;
  e.suppressed = 0;
}

void ActiveWarnings::set(const std::string& key, const std::string& text) {
  active_[key] = text;
  if (!quiet_) log_.warn(key, text);
}

void ActiveWarnings::clear(const std::string& key) { active_.erase(key); }

std::vector<std::string> ActiveWarnings::texts() const {
  std::vector<std::string> out;
  for (const auto& [key, text] : active_) out.push_back(text);
  return out;
}

}  // namespace qdfleet
