// A real child process for integration tests: started with arguments, its stdout and stderr
// captured to files, stopped with a signal, waited for with a deadline.
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocap::testing {

class ChildProcess {
 public:
  // Starts `program` with `args`; output goes to files in a scratch directory.
  ChildProcess(const std::filesystem::path& program, const std::vector<std::string>& args);
  // Kills the process (SIGKILL) if it still runs.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  int pid() const { return pid_; }
  bool Running();
  // Sends a signal (SIGINT, SIGTERM, ...).
  void Signal(int signal);
  // Waits up to `timeout` for the exit; the exit status (or 128 + signal), nullopt on time-out.
  std::optional<int> Wait(std::chrono::milliseconds timeout);
  // What the process wrote so far.
  std::string Stdout() const;
  std::string Stderr() const;
  // Polls Stdout()+Stderr() until `needle` appears or `timeout` passes.
  bool WaitForOutput(const std::string& needle, std::chrono::milliseconds timeout) const;

 private:
  int pid_ = -1;
  std::optional<int> status_;
  std::filesystem::path out_, err_;
};

// Runs a program to completion (at most `timeout`), returning exit code and combined output.
struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
RunResult Run(const std::filesystem::path& program, const std::vector<std::string>& args,
              std::chrono::milliseconds timeout = std::chrono::seconds(120));

}  // namespace mocap::testing
