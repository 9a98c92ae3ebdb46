#pragma once
// Frames between cv::Mat and panoptes.msg.Frame: raw BGR8/GRAY8 or JPEG.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "panoptes/config/camera.pb.h"
#include "panoptes/frame.pb.h"

namespace panoptes {

// Fills width, height, encoding, step and data of `out` from `image`
// (CV_8UC3 BGR or CV_8UC1). For GRAY8 a colour image is converted, for BGR8
// a gray one. jpeg_quality 1..100. False (with `error`) if encoding fails.
bool encodeFrame(const cv::Mat& image, msg::Encoding encoding, int jpeg_quality, msg::Frame* out,
                 std::string* error = nullptr);

// The image of a frame. Raw encodings are wrapped without a copy (the Mat
// points into `frame`, which must outlive it); JPEG is decoded (always to
// BGR). Empty Mat and `error` set when the frame cannot be decoded: data
// short of its size, a JPEG whose header's size is not the frame's, one
// without a frame header or cut short (no end-of-image marker), one that
// does not decode.
cv::Mat decodeFrame(const msg::Frame& frame, std::string* error = nullptr);

// The size a JPEG's frame header (SOFn) gives, read without decoding;
// nullopt when `data` is not a JPEG or has no frame header before its scan.
std::optional<cv::Size> jpegSize(std::string_view data);
// Whether `data` ends with JPEG's end-of-image marker (trailing zero bytes
// allowed).
bool jpegEnds(std::string_view data);

// The bus encoding of a camera's configured one (unspecified: BGR8).
msg::Encoding encodingOf(config::FrameEncoding e);

// What a camera of the site sends: its configured encoding, and its size
// where the site fixes it (resize_width/height, else the size its
// intrinsics are for, `calibrated`, since they hold for no other size);
// width 0: any size.
struct FrameShape {
  msg::Encoding encoding = msg::BGR8;
  std::uint32_t width = 0, height = 0;
};
FrameShape frameShapeOf(const config::Camera& camera, cv::Size calibrated = {});
// "" when `frame` has that encoding and size, else why not ("frame of
// 1280x720, camera cam1 sends 640x480").
std::string checkFrameShape(const msg::Frame& frame, const FrameShape& shape);

// How many frames in a row before this one showed the very same picture
// (the same bytes, size and encoding): 0 for a new picture. A camera whose
// stream is stuck repeats its picture while its frames go on; sensor noise
// alone makes a live camera's pictures differ. The tracker counts this on
// every frame it takes and says it in Tracks2D.same_picture_frames, so the
// console tells a frozen camera without taking every frame itself. Costs a
// copy of the frame's bytes (kept for the next one) and a compare that
// stops at the first differing byte: 15-50 us for 640x480 BGR here,
// against 133 us for hashing it.
class PictureRepeats {
 public:
  std::uint32_t observe(const msg::Frame& frame);

 private:
  std::string last_;
  std::uint32_t width_ = 0, height_ = 0;
  msg::Encoding encoding_ = msg::ENCODING_UNSPECIFIED;
  bool seen_ = false;
  std::uint32_t repeats_ = 0;
};

}  // namespace panoptes
