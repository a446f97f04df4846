// A child process: started with arguments, stdout and stderr captured to files, stopped with a
// signal, waited for with a deadline. The demo and the deployment launcher start the system's
// processes with it; integration tests start real processes with it.
//
//   ChildProcess tracker("build/bin/mocap-tracker", {"--skeleton", "a.skeleton.json"}, log_dir);
//   if (!tracker.WaitForOutput("tracking", std::chrono::seconds(5))) ...
//   tracker.Signal(SIGINT);
//   std::optional<int> status = tracker.Wait(std::chrono::seconds(1));
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace mocap {

class ChildProcess {
 public:
  // Starts `program` with `args`; stdout and stderr go to `<log_dir>/<log_name>.out` and `.err`
  // (log_name defaults to the program's file name). Check started() for a failed fork.
  ChildProcess(const std::filesystem::path& program, const std::vector<std::string>& args,
               const std::filesystem::path& log_dir, std::string log_name = "");
  // Kills the process (SIGKILL) if it still runs.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  bool started() const { return pid_ > 0; }
  int pid() const { return pid_; }
  bool Running();
  // Sends a signal (SIGINT, SIGTERM, ...) if the process still runs.
  void Signal(int signal);
  // Waits up to `timeout` for the exit: the exit code (or 128 + signal); nullopt on time-out.
  // An exec that failed exits with 127.
  std::optional<int> Wait(std::chrono::milliseconds timeout);
  // What the process wrote so far.
  std::string Stdout() const;
  std::string Stderr() const;
  const std::filesystem::path& stdout_path() const { return out_; }
  const std::filesystem::path& stderr_path() const { return err_; }
  // Polls Stdout() and Stderr() until `needle` appears, the process exits, or `timeout` passes.
  bool WaitForOutput(const std::string& needle, std::chrono::milliseconds timeout);

 private:
  int pid_ = -1;
  std::optional<int> status_;
  std::filesystem::path out_, err_;
};

// Runs a program to completion (killed after `timeout`, exit_code -1 then).
struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
RunResult RunProcess(const std::filesystem::path& program, const std::vector<std::string>& args,
                     const std::filesystem::path& log_dir, std::chrono::milliseconds timeout);

}  // namespace mocap
