#include "progress_line.h"

#include <cstdio>

#include <unistd.h>

#include <fmt/format.h>

namespace dlvins::app {

ProgressLine::ProgressLine(bool enabled)
    : enabled_(enabled), start_(std::chrono::steady_clock::now()), last_(start_ - std::chrono::seconds(1)) {}

bool ProgressLine::stderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

std::string ProgressLine::format(const pipeline::RunProgress& p, double elapsed_s) {
  const double fps = elapsed_s > 0.0 ? static_cast<double>(p.frames) / elapsed_s : 0.0;
  std::string line = p.total > 0 ? fmt::format("frame {}/{} ({:.0f} %)", p.frames, p.total,
                                               100.0 * static_cast<double>(p.frames) / static_cast<double>(p.total))
                                 : fmt::format("frame {}", p.frames);
  line += fmt::format(", {:.1f} frames/s, {}, {} poses, {} resets", fps, p.initialized ? "initialized" : "initializing",
                      p.poses, p.resets);
  if (p.faults > 0) line += fmt::format(", {} faults", p.faults);
  if (p.total > p.frames && fps > 0.0) {
    const auto left = static_cast<long>(static_cast<double>(p.total - p.frames) / fps + 0.5);
    line += fmt::format(", {}:{:02d} left", left / 60, left % 60);
  }
  return line;
}

void ProgressLine::update(const pipeline::RunProgress& p) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < std::chrono::milliseconds(250)) return;
  last_ = now;
  // \r and "erase to the end of the line": the line is rewritten in place.
  fmt::print(stderr, "\r{}\x1b[K", format(p, std::chrono::duration<double>(now - start_).count()));
  std::fflush(stderr);
  shown_ = true;
}

void ProgressLine::finish() {
  if (!shown_) return;
  fmt::print(stderr, "\r\x1b[K");
  std::fflush(stderr);
  shown_ = false;
}

}  // namespace dlvins::app
