#include "sim_worker/renderer.h"

#include <GL/osmesa.h>

#include <cstring>

#include "common/error.h"
#include "common/log.h"

namespace fdp::sim {

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;  // OSMesa colour buffer (RGBA)
  const mjModel* model = nullptr;
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  std::vector<unsigned char> pixels;  // bottom-up RGB from mjr_readPixels
};

Renderer::Renderer(const mjModel* model, int width, int height)
    : impl_(std::make_unique<Impl>()), width_(width), height_(height) {
  if (width <= 0 || height <= 0)
    fail("renderer: image size must be positive, got {}x{}", width, height);
  if (width > model->vis.global.offwidth || height > model->vis.global.offheight)
    fail(
        "renderer: image {}x{} exceeds the model's offscreen buffer {}x{} (visual/global "
        "offwidth/offheight)",
        width, height, model->vis.global.offwidth, model->vis.global.offheight);
  auto& I = *impl_;
  I.model = model;
  I.ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 8, nullptr);
  if (!I.ctx) fail("renderer: OSMesaCreateContextExt failed");
  I.buffer.resize(static_cast<size_t>(model->vis.global.offwidth) * model->vis.global.offheight *
                  4);
  if (!OSMesaMakeCurrent(I.ctx, I.buffer.data(), GL_UNSIGNED_BYTE, model->vis.global.offwidth,
                         model->vis.global.offheight))
    fail("renderer: OSMesaMakeCurrent failed");
  mjv_defaultScene(&I.scene);
  mjv_defaultCamera(&I.camera);
  mjv_defaultOption(&I.option);
  mjr_defaultContext(&I.context);
  mjv_makeScene(model, &I.scene, 2000);
  mjr_makeContext(model, &I.context, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &I.context);
  if (I.context.currentBuffer != mjFB_OFFSCREEN)
    fail("renderer: offscreen framebuffer not supported by this GL context");
  I.pixels.resize(static_cast<size_t>(width) * height * 3);
  fdp::log::get("sim")->debug("renderer {}x{} ready (OSMesa)", width, height);
}

Renderer::~Renderer() {
  auto& I = *impl_;
  if (I.ctx) {
    OSMesaMakeCurrent(I.ctx, I.buffer.data(), GL_UNSIGNED_BYTE, I.model->vis.global.offwidth,
                      I.model->vis.global.offheight);
    mjr_freeContext(&I.context);
    mjv_freeScene(&I.scene);
    OSMesaDestroyContext(I.ctx);
  }
}

void Renderer::render(const mjData* d, int camera_id, std::vector<uint8_t>& rgb) {
  auto& I = *impl_;
  OSMesaMakeCurrent(I.ctx, I.buffer.data(), GL_UNSIGNED_BYTE, I.model->vis.global.offwidth,
                    I.model->vis.global.offheight);
  if (camera_id >= 0) {
    I.camera.type = mjCAMERA_FIXED;
    I.camera.fixedcamid = camera_id;
  } else {
    I.camera.type = mjCAMERA_FREE;
  }
  mjv_updateScene(I.model, const_cast<mjData*>(d), &I.option, nullptr, &I.camera, mjCAT_ALL,
                  &I.scene);
  mjrRect viewport = {0, 0, width_, height_};
  mjr_render(viewport, &I.scene, &I.context);
  mjr_readPixels(I.pixels.data(), nullptr, viewport, &I.context);
  rgb.resize(I.pixels.size());
  const size_t row = static_cast<size_t>(width_) * 3;
  for (int y = 0; y < height_; ++y)
    std::memcpy(rgb.data() + y * row, I.pixels.data() + (height_ - 1 - y) * row, row);
}

}  // namespace fdp::sim
