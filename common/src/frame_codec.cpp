#include "panoptes/common/frame_codec.hpp"

#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace panoptes {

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
      cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(frame.data().size()), CV_8UC1, data), cv::IMREAD_COLOR);
      if (img.empty() && error) *error = "JPEG frame does not decode";
      return img;
    }
    default:
      if (error) *error = "unknown frame encoding";
      return {};
  }
}

}  // namespace panoptes
