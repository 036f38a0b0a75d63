#pragma once
// A progress bar with ETA on stderr, for long commands. Silent when stderr is not a terminal,
// except for a line at each 10 % step, so logs stay readable.
#include <chrono>
#include <string>

namespace rallies::cli {

class Progress {
 public:
  Progress(std::string label, double total, bool enabled = true);
  /// Sets the amount done (0..total) and redraws.
  void update(double done);
  /// The same, with a note after the ETA (loss terms, say).
  void update(double done, const std::string& note);
  /// Completes the bar and ends the line.
  void finish();
  /// Ends the line where the bar stands (work stopped before its end).
  void stop();

 private:
  std::string label_;
  double total_;
  bool enabled_;
  bool tty_;
  int last_decile_ = -1;
  std::string note_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace rallies::cli
