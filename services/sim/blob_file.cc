#include "services/sim/blob_file.h"

namespace mocap::sim {
namespace {

void AppendVarint(uint64_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

// Largest message accepted: a camera frame is a few kB; anything bigger is corruption.
constexpr uint64_t kMaxMessageBytes = 64u << 20;

}  // namespace

Result<BlobFileWriter> BlobFileWriter::Create(const std::filesystem::path& path) {
  BlobFileWriter w;
  w.path_ = path;
  w.out_ = std::make_unique<std::ofstream>(path, std::ios::binary | std::ios::trunc);
  if (!*w.out_) return Unavailable(path.string() + ": cannot create the blob file");
  return w;
}

Status BlobFileWriter::Write(const v1::BlobFrame& frame) {
  if (!out_) return FailedPrecondition(path_.string() + ": blob file is closed");
  buffer_.clear();
  const size_t size = frame.ByteSizeLong();
  AppendVarint(size, &buffer_);
  const size_t head = buffer_.size();
  buffer_.resize(head + size);
  if (!frame.SerializeToArray(buffer_.data() + head, static_cast<int>(size)))
    return Internal(path_.string() + ": cannot serialise a BlobFrame");
  out_->write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  if (!*out_) return Unavailable(path_.string() + ": write failed");
  return Status::Ok();
}

Status BlobFileWriter::Close() {
  if (!out_) return Status::Ok();
  out_->close();
  const bool ok = !out_->fail();
  out_.reset();
  if (!ok) return Unavailable(path_.string() + ": closing the blob file failed");
  return Status::Ok();
}

Result<BlobFileReader> BlobFileReader::Open(const std::filesystem::path& path) {
  BlobFileReader r;
  r.path_ = path;
  r.in_ = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!*r.in_) return NotFound(path.string() + ": cannot open the blob file");
  return r;
}

Result<bool> BlobFileReader::Next(v1::BlobFrame* frame) {
  const int64_t start = offset_;
  auto where = [&] { return path_.string() + ": message at byte " + std::to_string(start); };
  uint64_t size = 0;
  int shift = 0;
  for (;;) {
    const int c = in_->get();
    if (c == std::char_traits<char>::eof()) {
      if (shift == 0) return false;  // clean end between messages
      return DataLoss(where() + ": file ends inside the length prefix");
    }
    ++offset_;
    size |= static_cast<uint64_t>(c & 0x7F) << shift;
    if (!(c & 0x80)) break;
    shift += 7;
    if (shift > 63) return DataLoss(where() + ": malformed length prefix");
  }
  if (size > kMaxMessageBytes)
    return DataLoss(where() + ": length " + std::to_string(size) + " is implausible (corrupt file?)");
  buffer_.resize(size);
  in_->read(buffer_.data(), static_cast<std::streamsize>(size));
  if (static_cast<uint64_t>(in_->gcount()) != size)
    return DataLoss(where() + ": file ends " + std::to_string(size - in_->gcount()) +
                    " bytes before the end of the message");
  offset_ += static_cast<int64_t>(size);
  if (!frame->ParseFromArray(buffer_.data(), static_cast<int>(size)))
    return DataLoss(where() + ": not a mocap.v1.BlobFrame");
  return true;
}

Result<std::vector<v1::BlobFrame>> ReadBlobFile(const std::filesystem::path& path) {
  Result<BlobFileReader> reader = BlobFileReader::Open(path);
  if (!reader.ok()) return reader.status();
  std::vector<v1::BlobFrame> frames;
  for (;;) {
    v1::BlobFrame frame;
    Result<bool> more = reader->Next(&frame);
    if (!more.ok()) return more.status();
    if (!more.value()) break;
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace mocap::sim
