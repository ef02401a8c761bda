#pragma once
// Offscreen RGB rendering through OSMesa (software GL, no display needed). One Renderer owns one
// OSMesa context and one MuJoCo render context for one model; it makes its context current on
// every call, so renderers may be used from different threads (one renderer per thread).
#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace fdp::sim {

struct RenderOptions {
  bool shadows = true;
  // Shadow map resolution; 0: 4 x the larger image side, clamped to [256, 2048].
  int shadow_size = 0;
};

class Renderer {
 public:
  // Renders `model` (which must outlive the renderer) at width x height (at most 4096 x 4096).
  // The renderer keeps its own copy of the model's visual settings: offscreen buffer of exactly
  // the image size, shadow map sized for it.
  Renderer(const mjModel* model, int width, int height, RenderOptions options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders camera `camera_id` of the model for data `d` into rgb (height x width x 3,
  // top-down rows: MuJoCo's bottom-up rows are flipped).
  void render(const mjData* d, int camera_id, std::vector<uint8_t>& rgb);
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int width_, height_;
};

}  // namespace fdp::sim
