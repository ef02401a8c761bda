#include "sim_worker/video.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/atomic_file.h"
#include "common/error.h"
#include "sim_worker/layout.h"

namespace fdp::sim {
namespace {
cv::Mat frame_bgr(const std::vector<uint8_t>& frames, int width, int height, size_t i) {
  cv::Mat rgb(height, width, CV_8UC3,
              const_cast<uint8_t*>(frames.data() + i * static_cast<size_t>(width) * height * 3));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}
size_t frame_count(const std::vector<uint8_t>& frames, int width, int height) {
  const size_t per = static_cast<size_t>(width) * height * 3;
  if (per == 0 || frames.size() % per != 0)
    fail("video: {} bytes is not a whole number of {}x{} RGB frames", frames.size(), width, height);
  return frames.size() / per;
}
}  // namespace

double film_fps() { return 1.0 / (kTimestep * kFrameSkip) / 2; }

std::vector<uint8_t> encode_video(const std::vector<uint8_t>& frames, int width, int height,
                                  double fps) {
  const size_t n = frame_count(frames, width, height);
  // OpenCV encodes to files only: a private temporary, read back and removed.
  static std::atomic<uint64_t> counter{0};
  const auto tmp = std::filesystem::temp_directory_path() /
                   fmt::format("fdp-film-{}-{}.mp4", ::getpid(), counter++);
  struct Remove {
    std::filesystem::path p;
    ~Remove() {
      std::error_code ec;
      std::filesystem::remove(p, ec);
    }
  } remove{tmp};
  {
    cv::VideoWriter w(tmp.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps,
                      cv::Size(width, height));
    if (!w.isOpened()) fail("video {}: OpenCV cannot open an mp4v writer", tmp.string());
    for (size_t i = 0; i < n; ++i) w.write(frame_bgr(frames, width, height, i));
  }
  std::ifstream in(tmp, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) fail("video {}: cannot read the encoded file back", tmp.string());
  if (bytes.empty()) fail("video: OpenCV wrote an empty file for {} frames", n);
  return bytes;
}

void write_video(const std::string& path, const std::vector<uint8_t>& frames, int width, int height,
                 double fps) {
  const auto bytes = encode_video(frames, width, height, fps);
  files::write_atomically(
      path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), "video");
}

void write_contact_sheet(const std::string& path, const std::vector<uint8_t>& frames, int width,
                         int height, int count, int columns) {
  const size_t n = frame_count(frames, width, height);
  if (n == 0) fail("contact sheet {}: no frames", path);
  count = std::max(1, std::min<int>(count, static_cast<int>(n)));
  columns = std::max(1, std::min(columns, count));
  const int rows = (count + columns - 1) / columns;
  cv::Mat sheet(rows * height, columns * width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int k = 0; k < count; ++k) {
    const size_t i = count == 1 ? 0 : k * (n - 1) / (count - 1);
    cv::Mat f = frame_bgr(frames, width, height, i);
    cv::putText(f, "t=" + std::to_string(i), cv::Point(3, 12 + height / 40),
                cv::FONT_HERSHEY_SIMPLEX, std::max(0.3, height / 300.0), cv::Scalar(255, 255, 255),
                1, cv::LINE_AA);
    f.copyTo(sheet(cv::Rect((k % columns) * width, (k / columns) * height, width, height)));
  }
  if (!cv::imwrite(path, sheet)) fail("contact sheet {}: OpenCV cannot write the PNG", path);
}

void write_labelled_sheet(const std::string& path, const std::vector<uint8_t>& frames, int width,
                          int height, const std::vector<std::string>& labels, int columns) {
  const size_t n = frame_count(frames, width, height);
  if (n == 0 || labels.size() != n)
    fail("sheet {}: {} frames but {} labels", path, n, labels.size());
  columns = std::max(1, std::min<int>(columns, static_cast<int>(n)));
  const int rows = (static_cast<int>(n) + columns - 1) / columns;
  cv::Mat sheet(rows * height, columns * width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < n; ++i) {
    cv::Mat f = frame_bgr(frames, width, height, i);
    cv::putText(f, labels[i], cv::Point(4, 14 + height / 40), cv::FONT_HERSHEY_SIMPLEX,
                std::max(0.35, height / 320.0), cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    f.copyTo(sheet(cv::Rect((i % columns) * width, (i / columns) * height, width, height)));
  }
  if (!cv::imwrite(path, sheet)) fail("sheet {}: OpenCV cannot write the PNG", path);
}

}  // namespace fdp::sim
