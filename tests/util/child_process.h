// Child processes for integration tests: mocap::ChildProcess with its output in the test's
// scratch directory.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "services/base/child_process.h"
#include "tests/util/test_paths.h"

namespace mocap::testing {

class ChildProcess : public mocap::ChildProcess {
 public:
  ChildProcess(const std::filesystem::path& program, const std::vector<std::string>& args)
      : mocap::ChildProcess(program, args, ScratchDir() / "logs") {}
};

using mocap::RunResult;

// Runs a program to completion (at most `timeout`), returning exit code and output.
inline RunResult Run(const std::filesystem::path& program, const std::vector<std::string>& args,
                     std::chrono::milliseconds timeout = std::chrono::seconds(120)) {
  return mocap::RunProcess(program, args, ScratchDir() / "logs", timeout);
}

}  // namespace mocap::testing
