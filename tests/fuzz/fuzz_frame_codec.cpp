// The frame codec on hostile frames: input = encoding (1 byte), width,
// height, step (2 bytes each, big-endian), then the frame's data. jpegSize
// and jpegEnds on the bytes as they are; then the frame as a receiver sees
// it: bus::checkPayload, and decodeFrame on what passes (every caller of
// decodeFrame takes frames from a Subscriber, which checks them first).
// Properties: decodeFrame gives an image of the declared size or none, and
// a raw frame that passed the checks always decodes.
#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core/utility.hpp>

#include "check.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/frame_codec.hpp"

namespace {
const bool kSetup = [] {
  cv::setNumThreads(0);  // decode on the calling thread: no pool to leak or race
  return true;
}();
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace panoptes;
  (void)kSetup;
  if (size < 7) return 0;
  auto u16 = [&](std::size_t i) { return static_cast<std::uint32_t>((data[i] << 8) | data[i + 1]); };
  const std::string_view bytes(reinterpret_cast<const char*>(data + 7), size - 7);
  if (auto s = jpegSize(bytes)) FUZZ_CHECK(s->width >= 0 && s->height >= 0);
  (void)jpegEnds(bytes);

  msg::Frame frame;
  frame.set_camera_id("cam1");
  frame.set_encoding(static_cast<msg::Encoding>(data[0] % 4));
  frame.set_width(u16(1));
  frame.set_height(u16(3));
  frame.set_step(u16(5));
  frame.set_data(bytes.data(), bytes.size());
  if (!bus::checkPayload(frame).empty()) return 0;
  std::string error;
  const cv::Mat img = decodeFrame(frame, &error);
  if (img.empty()) {
    FUZZ_CHECK(!error.empty());
    FUZZ_CHECK(frame.encoding() == msg::JPEG);
    return 0;
  }
  FUZZ_CHECK(img.cols == static_cast<int>(frame.width()) && img.rows == static_cast<int>(frame.height()));
  return 0;
}
