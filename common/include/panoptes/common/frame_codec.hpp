#pragma once
// Frames between cv::Mat and panoptes.msg.Frame: raw BGR8/GRAY8 or JPEG.
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "panoptes/frame.pb.h"

namespace panoptes {

// Fills width, height, encoding, step and data of `out` from `image`
// (CV_8UC3 BGR or CV_8UC1). For GRAY8 a colour image is converted, for BGR8
// a gray one. jpeg_quality 1..100. False (with `error`) if encoding fails.
bool encodeFrame(const cv::Mat& image, msg::Encoding encoding, int jpeg_quality, msg::Frame* out,
                 std::string* error = nullptr);

// The image of a frame. Raw encodings are wrapped without a copy (the Mat
// points into `frame`, which must outlive it); JPEG is decoded. Empty Mat
// and `error` set when the frame cannot be decoded.
cv::Mat decodeFrame(const msg::Frame& frame, std::string* error = nullptr);

}  // namespace panoptes
