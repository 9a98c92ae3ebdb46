#pragma once
// A camera's recording: its frames as JPEG with the tracks of each, one
// file per camera (tracker_node --record). Written as frames arrive, with
// no drawing and at most one JPEG encode per frame; annotated videos are
// drawn from it afterwards (panoptes_report annotate, the mosaic). No DDS.
//
//   auto w = RecordingWriter::create("cam1.rec", "cam1", &error);
//   w->append(recorded_frame, &error);
//   auto r = RecordingReader::open("cam1.rec", &error);
//   while (auto f = r->next()) draw(*f);
//
// File, little-endian: a header `PXRECv1\n` then the camera id as a record;
// then records
//   u32 magic 'PXRF' | u32 payload length | u32 CRC-32 of the payload | payload
// where the payload is a msg::RecordedFrame (idl/panoptes/recording.proto).
// A file cut short (a killed tracker, a full disk) ends at its last whole
// record: the reader stops there and says how many bytes were left over; a
// record whose CRC does not match is skipped and counted. A bad file never
// makes the reader throw or crash.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "panoptes/recording.pb.h"

namespace panoptes {

// Largest record a reader accepts (a frame of 8K UHD as JPEG is far less);
// a length above it is taken as damage, not allocated.
constexpr std::uint32_t kMaxRecordBytes = 64u << 20;

class RecordingWriter {
 public:
  // nullptr and `error` ("recording <path>: ...") when the file cannot be
  // created. An existing file is replaced.
  static std::unique_ptr<RecordingWriter> create(const std::filesystem::path& path, const std::string& camera_id,
                                                 std::string* error);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Appends one record, written through (one write(2), no buffer to lose
  // in a kill). False with `error` when it cannot be serialised or written
  // (a full disk): the file is cut back to its last whole record, and a
  // later append may succeed.
  bool append(const msg::RecordedFrame& frame, std::string* error = nullptr);
  std::uint64_t records() const { return records_; }
  std::uint64_t bytes() const { return bytes_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  RecordingWriter(int fd, std::filesystem::path path);
  int fd_;
  std::filesystem::path path_;
  std::uint64_t records_ = 0;
  std::uint64_t bytes_ = 0;
  std::string buffer_;  // one framed record, reused
};

struct RecordingStats {
  std::uint64_t records = 0;       // whole records read
  std::uint64_t corrupt = 0;       // skipped: CRC mismatch or payload that does not parse
  std::uint64_t trailing_bytes = 0;  // after the last whole record (a file cut short)
};

class RecordingReader {
 public:
  // nullptr and `error` when the file cannot be opened or is not a recording.
  static std::unique_ptr<RecordingReader> open(const std::filesystem::path& path, std::string* error);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const std::string& cameraId() const { return camera_id_; }
  // The next whole, intact record; nullopt at the end (or at damage that
  // ends the file: a bad magic or a length past kMaxRecordBytes).
  std::optional<msg::RecordedFrame> next();
  const RecordingStats& stats() const { return stats_; }
  // What was wrong with the file, for a report's notes ("" when nothing).
  std::string problems() const;

 private:
  RecordingReader(std::FILE* f, std::filesystem::path path);
  std::FILE* f_;
  std::filesystem::path path_;
  std::string camera_id_;
  RecordingStats stats_;
  std::string damage_;  // why reading stopped early
  std::string buffer_;
};

}  // namespace panoptes
