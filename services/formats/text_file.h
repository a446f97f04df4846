// Whole-file text I/O shared by the text formats (TRC, BVH): the error names the path.
#pragma once

#include <filesystem>
#include <string>

#include "services/base/status.h"

namespace mocap::formats {

// The file's bytes; NotFound when it cannot be opened.
Result<std::string> ReadTextFile(const std::filesystem::path& path);
// Replaces the file with `text`; Unavailable when it cannot be opened, DataLoss when a write fails.
Status WriteTextFile(const std::filesystem::path& path, const std::string& text);

}  // namespace mocap::formats
