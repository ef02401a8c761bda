// Offscreen rendering (OSMesa), videos and contact sheets.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "common/error.h"
#include "sim_worker/env.h"
#include "sim_worker/renderer.h"
#include "sim_worker/runner.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"
#include "sim_worker/video.h"

namespace fdp::sim {
namespace {

double row_mean(const std::vector<uint8_t>& img, int w, int y) {
  double s = 0;
  for (int x = 0; x < w * 3; ++x) s += img[y * w * 3 + x];
  return s / (w * 3);
}

TEST(sim_renderer, RendersTheSceneTopDown) {
  auto task = load_task("pick-place");
  Env env(task);
  env.reset(0);
  Renderer r(task->model(), 84, 84);
  std::vector<uint8_t> img;
  r.render(env.data(), task->camera_id, img);
  ASSERT_EQ(img.size(), 84u * 84u * 3u);
  // The front camera sees dark background at the top and the lit table at the bottom: rows are
  // top-down (MuJoCo's bottom-up rows flipped).
  EXPECT_LT(row_mean(img, 84, 1), row_mean(img, 84, 80) - 40);
  // The blue block is visible: some pixels are clearly blue.
  int blue = 0;
  for (size_t i = 0; i < img.size(); i += 3) blue += img[i + 2] > img[i] + 60 && img[i + 2] > 100;
  EXPECT_GT(blue, 3);
  // Moving the block changes the image; the same state renders the same image.
  std::vector<uint8_t> again;
  r.render(env.data(), task->camera_id, again);
  EXPECT_EQ(img, again);
  Env moved(task);
  moved.reset(1);
  std::vector<uint8_t> other;
  r.render(moved.data(), task->camera_id, other);
  EXPECT_NE(img, other);
}

TEST(sim_renderer, SizesAndTwoRenderersCoexist) {
  auto task = load_task("reach");
  Env env(task);
  env.reset(0);
  Renderer a(task->model(), 128, 128), b(task->model(), 64, 48);
  std::vector<uint8_t> ia, ib;
  a.render(env.data(), task->camera_id, ia);
  b.render(env.data(), task->camera_id, ib);
  a.render(env.data(), task->camera_id, ia);
  EXPECT_EQ(ia.size(), 128u * 128u * 3u);
  EXPECT_EQ(ib.size(), 64u * 48u * 3u);
  EXPECT_THROW(Renderer(task->model(), 5000, 10), InputError);
  EXPECT_THROW(Renderer(task->model(), 0, 10), InputError);
}

TEST(sim_video, WritesMp4AndContactSheet) {
  auto task = load_task("button-press");
  Env env(task);
  Renderer r(task->model(), 96, 72);
  ScriptedPolicy p("straight");
  EpisodeOptions eo;
  eo.seed = 2;
  eo.renderer = &r;
  eo.steps_after_success = 2;
  EpisodeRecord rec;
  auto res = run_episode(env, p, eo, &rec);
  ASSERT_TRUE(res.success);
  ASSERT_EQ(rec.images.size(), rec.actions.size() * 96 * 72 * 3);
  const auto dir =
      std::filesystem::temp_directory_path() / ("fdp_video_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string mp4 = (dir / "e.mp4").string(), png = (dir / "e.png").string();
  write_video(mp4, rec.images, 96, 72, 40);
  write_contact_sheet(png, rec.images, 96, 72, 8, 4);
  cv::VideoCapture cap(mp4);
  ASSERT_TRUE(cap.isOpened());
  EXPECT_EQ(static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT)),
            static_cast<int>(rec.actions.size()));
  cv::Mat sheet = cv::imread(png);
  ASSERT_FALSE(sheet.empty());
  EXPECT_EQ(sheet.cols, 4 * 96);
  EXPECT_EQ(sheet.rows, 2 * 72);
  EXPECT_THROW(write_contact_sheet(png, std::vector<uint8_t>(10), 96, 72), InputError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fdp::sim
