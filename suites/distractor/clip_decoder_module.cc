// The entry point of libeh_video.so: clip decoding with OpenCV (FFmpeg backend), resizing and
// the conversion to the library's channels-first RGB layout. Nothing but the entry point is
// exported.
#include <algorithm>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "suites/distractor/clip_decoder.h"

namespace eh::suites::distractor {
namespace {

// Converts one decoded BGR (or grey) frame into the library's CHW RGB layout at width×height.
void ToChw(const cv::Mat& decoded, int width, int height, bool grayscale, cv::Mat* resized,
           cv::Mat* converted, std::vector<uint8_t>* out) {
  // INTER_AREA averages source pixels, the right filter for the large down-scales here.
  cv::resize(decoded, *resized, cv::Size(width, height), 0.0, 0.0, cv::INTER_AREA);
  const size_t plane = static_cast<size_t>(width) * height;
  out->resize(3 * plane);
  uint8_t* r = out->data();
  uint8_t* g = r + plane;
  uint8_t* b = g + plane;
  if (grayscale) {
    if (resized->channels() == 1) {
      *converted = *resized;
    } else {
      cv::cvtColor(*resized, *converted, cv::COLOR_BGR2GRAY);
    }
    for (int y = 0; y < height; ++y) {
      const uint8_t* src = converted->ptr<uint8_t>(y);
      const size_t row = static_cast<size_t>(y) * width;
      std::copy(src, src + width, r + row);
      std::copy(src, src + width, g + row);
      std::copy(src, src + width, b + row);
    }
    return;
  }
  if (resized->channels() == 1) {
    cv::cvtColor(*resized, *converted, cv::COLOR_GRAY2BGR);
  } else {
    *converted = *resized;
  }
  // OpenCV decodes BGR: the split into planes also swaps to RGB.
  for (int y = 0; y < height; ++y) {
    const uint8_t* src = converted->ptr<uint8_t>(y);
    const size_t row = static_cast<size_t>(y) * width;
    for (int x = 0; x < width; ++x) {
      b[row + x] = src[3 * x];
      g[row + x] = src[3 * x + 1];
      r[row + x] = src[3 * x + 2];
    }
  }
}

ClipFrames Decode(const std::string& path, int max_frames, int width, int height, bool grayscale) {
  ClipFrames frames;
  try {
    // Always FFmpeg: one decoder for every clip makes the decoded pixels (and so the
    // observations) the same from run to run, whichever GStreamer plugins are installed.
    cv::VideoCapture capture(path, cv::CAP_FFMPEG);
    cv::Mat decoded, resized, converted;
    while (capture.isOpened() && static_cast<int>(frames.size()) < max_frames &&
           capture.read(decoded) && !decoded.empty()) {
      frames.emplace_back();
      ToChw(decoded, width, height, grayscale, &resized, &converted, &frames.back());
    }
  } catch (const std::exception&) {
    frames.clear();  // a clip OpenCV throws on counts as one that does not decode
  }
  return frames;
}

const VideoModuleV1 kEntry = {{kVideoModuleAbi, EVALHARNESS_BUILD_ID}, Decode};

}  // namespace
}  // namespace eh::suites::distractor

extern "C" __attribute__((visibility("default"))) const void* evalharness_video_v1() {
  return &eh::suites::distractor::kEntry;
}
