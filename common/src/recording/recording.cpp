#include "panoptes/common/recording.hpp"

#include "panoptes/common/file_io.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <unistd.h>

namespace panoptes {

namespace {

constexpr char kFileMagic[8] = {'P', 'X', 'R', 'E', 'C', 'v', '1', '\n'};
constexpr std::uint32_t kRecordMagic = 0x46525850;  // "PXRF" little-endian
constexpr std::size_t kHeader = 12;                 // magic, length, crc

using fileio::getU32;
using fileio::putU32;
using fileio::writeAll;

std::uint32_t crcOf(const char* data, std::size_t n) { return fileio::crc32(std::string_view(data, n)); }

std::string prefix(const std::filesystem::path& path) { return "recording " + path.string() + ": "; }

// The 12-byte header of a record of `payload`.
void header(char* h, std::string_view payload) {
  putU32(h, kRecordMagic);
  putU32(h + 4, static_cast<std::uint32_t>(payload.size()));
  putU32(h + 8, crcOf(payload.data(), payload.size()));
}

}  // namespace

RecordingWriter::RecordingWriter(int fd, std::filesystem::path path) : fd_(fd), path_(std::move(path)) {}

RecordingWriter::~RecordingWriter() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<RecordingWriter> RecordingWriter::create(const std::filesystem::path& path,
                                                         const std::string& camera_id, std::string* error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (error) *error = prefix(path) + "cannot create: " + std::strerror(errno);
    return nullptr;
  }
  std::unique_ptr<RecordingWriter> w(new RecordingWriter(fd, path));
  std::string head(kFileMagic, sizeof kFileMagic);
  char h[kHeader];
  header(h, camera_id);
  head.append(h, kHeader).append(camera_id);
  if (!writeAll(fd, head.data(), head.size())) {
    if (error) *error = prefix(path) + "cannot write its header: " + std::strerror(errno);
    return nullptr;
  }
  w->bytes_ = head.size();
  return w;
}

// One write(2) of header and payload; on a failed or short write the file
// is cut back to its last whole record, so a later append (space freed)
// follows a whole record and the reader reads on.
bool RecordingWriter::append(const msg::RecordedFrame& frame, std::string* error) {
  buffer_.assign(kHeader, '\0');
  if (!frame.AppendToString(&buffer_) || buffer_.size() - kHeader > kMaxRecordBytes) {
    if (error) *error = prefix(path_) + "frame " + std::to_string(frame.frame().seq()) + " cannot be recorded (" +
                        std::to_string(buffer_.size() - kHeader) + " bytes)";
    return false;
  }
  header(buffer_.data(), std::string_view(buffer_).substr(kHeader));
  if (!writeAll(fd_, buffer_.data(), buffer_.size())) {
    const int e = errno;
    if (::ftruncate(fd_, static_cast<off_t>(bytes_)) != 0 || ::lseek(fd_, static_cast<off_t>(bytes_), SEEK_SET) < 0) {
      if (error) *error = prefix(path_) + "write failed (" + std::strerror(e) + ") and the file cannot be cut back to its last whole record: " + std::strerror(errno);
      return false;
    }
    if (error) *error = prefix(path_) + "write failed: " + std::strerror(e);
    return false;
  }
  ++records_;
  bytes_ += buffer_.size();
  return true;
}

RecordingReader::RecordingReader(std::FILE* f, std::filesystem::path path) : f_(f), path_(std::move(path)) {}

RecordingReader::~RecordingReader() {
  if (f_) std::fclose(f_);
}

std::unique_ptr<RecordingReader> RecordingReader::open(const std::filesystem::path& path, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    if (error) *error = prefix(path) + "cannot open: " + std::strerror(errno);
    return nullptr;
  }
  std::unique_ptr<RecordingReader> r(new RecordingReader(f, path));
  char magic[sizeof kFileMagic];
  char h[kHeader];
  if (std::fread(magic, 1, sizeof magic, f) != sizeof magic || std::memcmp(magic, kFileMagic, sizeof magic) != 0) {
    if (error) *error = prefix(path) + "not a Panoptes recording (no PXRECv1 header)";
    return nullptr;
  }
  const std::uint32_t n = std::fread(h, 1, kHeader, f) == kHeader ? getU32(h + 4) : 0;
  std::string id(n <= 128 ? n : 0, '\0');
  if (getU32(h) != kRecordMagic || n == 0 || n > 128 || std::fread(id.data(), 1, n, f) != n ||
      crcOf(id.data(), n) != getU32(h + 8)) {
    if (error) *error = prefix(path) + "its header's camera id is damaged";
    return nullptr;
  }
  r->camera_id_ = std::move(id);
  return r;
}

std::optional<msg::RecordedFrame> RecordingReader::next() {
  while (f_ && damage_.empty()) {
    char h[kHeader];
    const std::size_t got = std::fread(h, 1, kHeader, f_);
    if (got == 0) return std::nullopt;  // the end
    if (got < kHeader) {
      stats_.trailing_bytes += got;
      damage_ = "cut short: " + std::to_string(stats_.trailing_bytes) + " byte(s) after the last whole record";
      return std::nullopt;
    }
    const std::uint32_t n = getU32(h + 4);
    if (getU32(h) != kRecordMagic || n > kMaxRecordBytes) {
      damage_ = "damaged after record " + std::to_string(stats_.records + stats_.corrupt) +
                " (bad record header); the rest is not read";
      return std::nullopt;
    }
    buffer_.resize(n);
    const std::size_t body = std::fread(buffer_.data(), 1, n, f_);
    if (body < n) {
      stats_.trailing_bytes += kHeader + body;
      damage_ = "cut short: " + std::to_string(stats_.trailing_bytes) + " byte(s) after the last whole record";
      return std::nullopt;
    }
    msg::RecordedFrame frame;
    if (crcOf(buffer_.data(), n) != getU32(h + 8) || !frame.ParseFromString(buffer_)) {
      ++stats_.corrupt;
      continue;
    }
    ++stats_.records;
    return frame;
  }
  return std::nullopt;
}

std::string RecordingReader::problems() const {
  std::string out = damage_;
  if (stats_.corrupt > 0)
    out += (out.empty() ? "" : "; ") + std::to_string(stats_.corrupt) + " record(s) skipped (CRC mismatch)";
  return out;
}

}  // namespace panoptes
