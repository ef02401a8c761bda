#include "sim_worker/renderer.h"

#include <GL/osmesa.h>
#include <dlfcn.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "common/error.h"
#include "common/log.h"

namespace fdp::sim {

namespace {

// libOSMesa (and the LLVM it pulls in, ~45 MB resident) is loaded on first use, so a process
// that never renders does not carry it. RTLD_GLOBAL: MuJoCo's GL loader finds the gl* entry
// points among the global symbols.
struct OsMesaApi {
  decltype(&OSMesaCreateContextExt) create_context_ext;
  decltype(&OSMesaMakeCurrent) make_current;
  decltype(&OSMesaDestroyContext) destroy_context;
};

const OsMesaApi& osmesa() {
  static const OsMesaApi api = [] {
    void* lib = nullptr;
    std::string errors;
    for (const char* name : {"libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"}) {
      lib = dlopen(name, RTLD_NOW | RTLD_GLOBAL);
      if (lib) break;
      errors += std::string(" ") + dlerror();
    }
    if (!lib) fail("renderer: cannot load OSMesa (Debian package libosmesa6):{}", errors);
    OsMesaApi a;
    a.create_context_ext =
        reinterpret_cast<decltype(a.create_context_ext)>(dlsym(lib, "OSMesaCreateContextExt"));
    a.make_current = reinterpret_cast<decltype(a.make_current)>(dlsym(lib, "OSMesaMakeCurrent"));
    a.destroy_context =
        reinterpret_cast<decltype(a.destroy_context)>(dlsym(lib, "OSMesaDestroyContext"));
    if (!a.create_context_ext || !a.make_current || !a.destroy_context)
      fail("renderer: libOSMesa lacks OSMesaCreateContextExt/MakeCurrent/DestroyContext");
    return a;
  }();
  return api;
}

}  // namespace

struct Renderer::Impl {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;  // OSMesa colour buffer (RGBA)
  const mjModel* model = nullptr;     // the caller's model (data layout)
  mjModel* render_model = nullptr;    // copy with this renderer's visual settings
  mjvScene scene;
  mjvCamera camera;
  mjvOption option;
  mjrContext context;
  std::vector<unsigned char> pixels;  // bottom-up RGB from mjr_readPixels
};

Renderer::Renderer(const mjModel* model, int width, int height, RenderOptions options)
    : impl_(std::make_unique<Impl>()), width_(width), height_(height) {
  if (width <= 0 || height <= 0 || width > 4096 || height > 4096)
    fail("renderer: image size must be within 1..4096, got {}x{}", width, height);
  auto& I = *impl_;
  I.model = model;
  I.render_model = mj_copyModel(nullptr, model);
  if (!I.render_model) fail("renderer: mj_copyModel failed");
  I.render_model->vis.global.offwidth = width;
  I.render_model->vis.global.offheight = height;
  I.render_model->vis.quality.shadowsize =
      options.shadow_size > 0 ? options.shadow_size
                              : std::min(2048, std::max(256, 4 * std::max(width, height)));
  I.ctx = osmesa().create_context_ext(OSMESA_RGBA, 24, 8, 8, nullptr);
  if (!I.ctx) fail("renderer: OSMesaCreateContextExt failed");
  I.buffer.resize(static_cast<size_t>(width) * height * 4);
  if (!osmesa().make_current(I.ctx, I.buffer.data(), GL_UNSIGNED_BYTE, width, height))
    fail("renderer: OSMesaMakeCurrent failed");
  mjv_defaultScene(&I.scene);
  mjv_defaultCamera(&I.camera);
  mjv_defaultOption(&I.option);
  mjr_defaultContext(&I.context);
  mjv_makeScene(I.render_model, &I.scene, 2000);
  I.scene.flags[mjRND_SHADOW] = options.shadows ? 1 : 0;
  mjr_makeContext(I.render_model, &I.context, mjFONTSCALE_100);
  mjr_setBuffer(mjFB_OFFSCREEN, &I.context);
  if (I.context.currentBuffer != mjFB_OFFSCREEN)
    fail("renderer: offscreen framebuffer not supported by this GL context");
  I.pixels.resize(static_cast<size_t>(width) * height * 3);
  fdp::log::get("sim")->debug("renderer {}x{} ready (OSMesa, shadows {})", width, height,
                              options.shadows);
}

Renderer::~Renderer() {
  auto& I = *impl_;
  if (I.ctx) {
    osmesa().make_current(I.ctx, I.buffer.data(), GL_UNSIGNED_BYTE, width_, height_);
    mjr_freeContext(&I.context);
    mjv_freeScene(&I.scene);
    osmesa().destroy_context(I.ctx);
  }
  if (I.render_model) mj_deleteModel(I.render_model);
}

void Renderer::render(const mjData* d, int camera_id, std::vector<uint8_t>& rgb) {
  auto& I = *impl_;
  osmesa().make_current(I.ctx, I.buffer.data(), GL_UNSIGNED_BYTE, width_, height_);
  if (camera_id >= 0) {
    I.camera.type = mjCAMERA_FIXED;
    I.camera.fixedcamid = camera_id;
  } else {
    I.camera.type = mjCAMERA_FREE;
  }
  mjv_updateScene(I.render_model, const_cast<mjData*>(d), &I.option, nullptr, &I.camera, mjCAT_ALL,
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
