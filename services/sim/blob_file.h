// The blob file (`blobs.pb`): per-camera blob frames of a recording, what the camera agent's
// replay source and the reconstructor's batch mode read.
//
// Format: a plain stream of mocap.v1.BlobFrame messages, each preceded by its size as a base-128
// varint — protobuf's standard length-delimited framing (C++ SerializeDelimitedToOstream,
// Java writeDelimitedTo, Python `_VarintBytes(len(m)) + m.SerializeToString()`). No file header.
// Frames come in frame order and, within a frame, in the rig's camera order; the frame number
// and the camera id are in each message's header and camera_id. The MCAP recorder replaces this
// file with `blobs.mcap` later; the messages stay the same.
//
//   Result<BlobFileReader> reader = BlobFileReader::Open("blobs.pb");
//   v1::BlobFrame frame;
//   while (true) {
//     Result<bool> more = reader->Next(&frame);
//     if (!more.ok()) return more.status();   // truncated or corrupt: names offset
//     if (!more.value()) break;               // clean end of file
//     Use(frame);
//   }
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "mocap/v1/camera.pb.h"
#include "services/base/status.h"

namespace mocap::sim {

class BlobFileWriter {
 public:
  static Result<BlobFileWriter> Create(const std::filesystem::path& path);
  Status Write(const v1::BlobFrame& frame);
  // Flushes and closes; the error names the file.
  Status Close();

 private:
  std::filesystem::path path_;
  std::unique_ptr<std::ofstream> out_;
  std::string buffer_;
};

class BlobFileReader {
 public:
  static Result<BlobFileReader> Open(const std::filesystem::path& path);
  // The next message into `frame`: true, or false at a clean end of file; an error (naming the
  // file and the byte offset) for a truncated or unparsable message.
  Result<bool> Next(v1::BlobFrame* frame);
  int64_t offset() const { return offset_; }

 private:
  std::filesystem::path path_;
  std::unique_ptr<std::ifstream> in_;
  int64_t offset_ = 0;
  std::string buffer_;
};

// The whole file at once.
Result<std::vector<v1::BlobFrame>> ReadBlobFile(const std::filesystem::path& path);

}  // namespace mocap::sim
