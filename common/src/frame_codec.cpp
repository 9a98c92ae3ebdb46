#include "panoptes/common/frame_codec.hpp"

#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace panoptes {

namespace {

unsigned byteAt(std::string_view d, std::size_t i) { return static_cast<unsigned char>(d[i]); }

}  // namespace

std::optional<cv::Size> jpegSize(std::string_view d) {
  if (d.size() < 4 || byteAt(d, 0) != 0xFF || byteAt(d, 1) != 0xD8) return std::nullopt;
  std::size_t i = 2;
  while (i + 4 <= d.size()) {
    if (byteAt(d, i) != 0xFF) return std::nullopt;  // a segment must start here
    const unsigned marker = byteAt(d, i + 1);
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {  // no length
      i += 2;
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // end, or a scan before any frame header
    const std::size_t length = (byteAt(d, i + 2) << 8) | byteAt(d, i + 3);
    if (length < 2 || i + 2 + length > d.size()) return std::nullopt;
    const bool frame_header = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame_header) {
      if (length < 7) return std::nullopt;
      const int h = static_cast<int>((byteAt(d, i + 5) << 8) | byteAt(d, i + 6));
      const int w = static_cast<int>((byteAt(d, i + 7) << 8) | byteAt(d, i + 8));
      return cv::Size(w, h);
    }
    i += 2 + length;
  }
  return std::nullopt;
}

bool jpegEnds(std::string_view d) {
  std::size_t n = d.size();
  while (n > 0 && d[n - 1] == '\0') --n;  // some encoders pad with zeros
  return n >= 4 && byteAt(d, n - 2) == 0xFF && byteAt(d, n - 1) == 0xD9;
}

bool encodeFrame(const cv::Mat& image, msg::Encoding encoding, int jpeg_quality, msg::Frame* out, std::string* error) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 1)) {
    if (error) *error = "frame image must be 8-bit BGR or gray";
    return false;
  }
  out->set_width(static_cast<std::uint32_t>(image.cols));
  out->set_height(static_cast<std::uint32_t>(image.rows));
  out->set_encoding(encoding);
  cv::Mat src = image;
  switch (encoding) {
    case msg::JPEG: {
      std::vector<std::uint8_t> buf;
      if (!cv::imencode(".jpg", image, buf, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality})) {
        if (error) *error = "JPEG encoding failed";
        return false;
      }
      out->set_step(0);
      out->set_data(buf.data(), buf.size());
      return true;
    }
    case msg::GRAY8:
      if (image.channels() == 3) cv::cvtColor(image, src, cv::COLOR_BGR2GRAY);
      break;
    case msg::BGR8:
      if (image.channels() == 1) cv::cvtColor(image, src, cv::COLOR_GRAY2BGR);
      break;
    default:
      if (error) *error = "unknown encoding";
      return false;
  }
  if (!src.isContinuous()) src = src.clone();
  const std::size_t row = static_cast<std::size_t>(src.cols) * src.elemSize();
  out->set_step(static_cast<std::uint32_t>(row));
  out->set_data(src.ptr<char>(), row * static_cast<std::size_t>(src.rows));
  return true;
}

cv::Mat decodeFrame(const msg::Frame& frame, std::string* error) {
  const int w = static_cast<int>(frame.width()), h = static_cast<int>(frame.height());
  auto* data = const_cast<char*>(frame.data().data());
  switch (frame.encoding()) {
    case msg::BGR8:
    case msg::GRAY8: {
      const int type = frame.encoding() == msg::BGR8 ? CV_8UC3 : CV_8UC1;
      const std::size_t row = static_cast<std::size_t>(w) * (frame.encoding() == msg::BGR8 ? 3u : 1u);
      const std::size_t step = frame.step() ? frame.step() : row;
      if (w <= 0 || h <= 0 || step < row || frame.data().size() < step * static_cast<std::size_t>(h - 1) + row) {
        if (error) *error = "frame data is smaller than its size says";
        return {};
      }
      return cv::Mat(h, w, type, data, step);
    }
    case msg::JPEG: {
      // The declared size is checked against the JPEG's own header before
      // decoding (a frame that lies about its size is refused, not decoded
      // into a surprise), and a JPEG cut short is refused too: libjpeg
      // would fill its missing rows with grey and only warn.
      const std::string_view bytes = frame.data();
      const auto size = jpegSize(bytes);
      auto fail = [&](const std::string& why) {
        if (error) *error = why + " (" + std::to_string(bytes.size()) + " bytes)";
        return cv::Mat();
      };
      if (!size) return fail("JPEG frame is corrupt: no frame header before its data");
      if (size->width != w || size->height != h)
        return fail("JPEG frame says " + std::to_string(w) + "x" + std::to_string(h) + " but its JPEG header says " +
                    std::to_string(size->width) + "x" + std::to_string(size->height));
      if (!jpegEnds(bytes)) return fail("JPEG frame is truncated: no end-of-image marker");
      cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, data), cv::IMREAD_COLOR);
      if (img.empty()) return fail("JPEG frame does not decode");
      if (img.cols != w || img.rows != h)
        return fail("JPEG frame says " + std::to_string(w) + "x" + std::to_string(h) + " but decodes to " +
                    std::to_string(img.cols) + "x" + std::to_string(img.rows));
      return img;
    }
    default:
      if (error) *error = "unknown frame encoding";
      return {};
  }
}

msg::Encoding encodingOf(config::FrameEncoding e) {
  switch (e) {
    case config::FRAME_GRAY8: return msg::GRAY8;
    case config::FRAME_JPEG: return msg::JPEG;
    default: return msg::BGR8;
  }
}

FrameShape frameShapeOf(const config::Camera& camera, cv::Size calibrated) {
  FrameShape s;
  s.encoding = encodingOf(camera.encoding());
  if (camera.resize_width() > 0 && camera.resize_height() > 0) {
    s.width = camera.resize_width();
    s.height = camera.resize_height();
  } else if (calibrated.width > 0 && calibrated.height > 0) {
    s.width = static_cast<std::uint32_t>(calibrated.width);
    s.height = static_cast<std::uint32_t>(calibrated.height);
  }
  return s;
}

std::string checkFrameShape(const msg::Frame& frame, const FrameShape& shape) {
  if (frame.encoding() != shape.encoding)
    return "frame encoded " + msg::Encoding_Name(frame.encoding()) + ", camera " + frame.camera_id() + " sends " +
           msg::Encoding_Name(shape.encoding);
  if (shape.width > 0 && (frame.width() != shape.width || frame.height() != shape.height))
    return "frame of " + std::to_string(frame.width()) + "x" + std::to_string(frame.height()) + ", camera " +
           frame.camera_id() + " sends " + std::to_string(shape.width) + "x" + std::to_string(shape.height);
  return {};
}

std::uint32_t PictureRepeats::observe(const msg::Frame& frame) {
  const bool same = seen_ && frame.width() == width_ && frame.height() == height_ && frame.encoding() == encoding_ &&
                    frame.data() == last_;
  repeats_ = same ? repeats_ + 1 : 0;
  if (!same) {
    last_.assign(frame.data());  // capacity kept: no allocation from frame to frame
    width_ = frame.width();
    height_ = frame.height();
    encoding_ = frame.encoding();
    seen_ = true;
  }
  return repeats_;
}

}  // namespace panoptes
