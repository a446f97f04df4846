#include "services/formats/text_file.h"

#include <fstream>
#include <sstream>

namespace mocap::formats {

Result<std::string> ReadTextFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path.string() + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

Status WriteTextFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Unavailable(path.string() + ": cannot open for writing");
  out << text;
  out.close();
  if (!out) return DataLoss(path.string() + ": write failed");
  return Status::Ok();
}

}  // namespace mocap::formats
