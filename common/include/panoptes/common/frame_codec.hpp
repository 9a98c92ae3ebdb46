#pragma once
// Frames between cv::Mat and panoptes.msg.Frame: raw BGR8/GRAY8 or JPEG.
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

}  // namespace panoptes
