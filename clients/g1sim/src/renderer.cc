#include "wla3/g1sim/renderer.h"

#include <GL/osmesa.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>

#include "sim_impl.h"

namespace wla3::g1sim {

const std::vector<std::string>& CameraNames() {
  static const std::vector<std::string> v = {"head", "hand_left", "hand_right"};
  return v;
}

Status RenderOptions::Validate() const {
  if (width < 8 || height < 8 || width > 2048 || height > 2048)
    return Status::InvalidArgument("RenderOptions: width and height must be within 8..2048");
  return Status::Ok();
}

struct Renderer::State {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> gl_buffer;
  mjvScene scn;
  mjvCamera cam;
  mjvOption opt;
  mjrContext con;
  bool made = false;
  std::vector<unsigned char> rgb_flip;
  std::vector<float> depth_raw;
  ~State() {
    if (made) {
      mjr_freeContext(&con);
      mjv_freeScene(&scn);
    }
    if (ctx) OSMesaDestroyContext(ctx);
  }
};

Renderer::Renderer(const Sim& sim, const RenderOptions& options)
    : sim_(sim), options_(options), state_(std::make_unique<State>()) {}
Renderer::~Renderer() = default;

Expected<std::unique_ptr<Renderer>> Renderer::Create(const Sim& sim, const RenderOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  const mjModel* m = sim.impl()->m;
  if (m->vis.global.offwidth < options.width || m->vis.global.offheight < options.height)
    return Status::InvalidArgument("Renderer: the model's offscreen buffer is smaller than " +
                                   std::to_string(options.width) + "x" +
                                   std::to_string(options.height));
  std::unique_ptr<Renderer> r(new Renderer(sim, options));
  State& st = *r->state_;
  st.ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (!st.ctx) return Status::Unavailable("Renderer: OSMesaCreateContextExt failed");
  const int w = m->vis.global.offwidth, h = m->vis.global.offheight;
  st.gl_buffer.resize(static_cast<size_t>(w) * h * 4);
  if (!OSMesaMakeCurrent(st.ctx, st.gl_buffer.data(), GL_UNSIGNED_BYTE, w, h))
    return Status::Unavailable("Renderer: OSMesaMakeCurrent failed");
  mjv_defaultScene(&st.scn);
  mjv_defaultCamera(&st.cam);
  mjv_defaultOption(&st.opt);
  mjr_defaultContext(&st.con);
  mjv_makeScene(m, &st.scn, 2000);
  mjr_makeContext(m, &st.con, mjFONTSCALE_100);
  st.made = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &st.con);
  if (st.con.currentBuffer != mjFB_OFFSCREEN)
    return Status::Unavailable("Renderer: no offscreen framebuffer");
  return r;
}

Status Renderer::Render(std::string_view camera, Family family, CameraFrame* out) {
  const Sim::Impl& s = *sim_.impl();
  State& st = *state_;
  const int cam_id = mj_name2id(s.m, mjOBJ_CAMERA, std::string(camera).c_str());
  if (cam_id < 0)
    return Status::InvalidArgument("unknown camera '" + std::string(camera) +
                                   "'; valid cameras: head, hand_left, hand_right, " +
                                   kOverviewCamera);
  if (!OSMesaMakeCurrent(st.ctx, st.gl_buffer.data(), GL_UNSIGNED_BYTE, s.m->vis.global.offwidth,
                         s.m->vis.global.offheight))
    return Status::Unavailable("Renderer: OSMesaMakeCurrent failed");
  for (int g = 0; g < mjNGROUP; ++g) st.opt.geomgroup[g] = 0;
  st.opt.geomgroup[0] = 1;
  switch (family) {
    case Family::kG1:
      st.opt.geomgroup[3] = st.opt.geomgroup[4] = 1;
      break;
    case Family::kHuman:
      st.opt.geomgroup[5] = 1;
      break;
    case Family::kUmi:
      st.opt.geomgroup[2] = st.opt.geomgroup[4] = 1;
      break;
  }
  st.opt.sitegroup[0] = 0;
  st.cam.type = mjCAMERA_FIXED;
  st.cam.fixedcamid = cam_id;
  mjv_updateScene(s.m, s.d, &st.opt, nullptr, &st.cam, mjCAT_ALL, &st.scn);
  const mjrRect viewport = {0, 0, options_.width, options_.height};
  mjr_render(viewport, &st.scn, &st.con);
  const size_t n = static_cast<size_t>(options_.width) * options_.height;
  st.rgb_flip.resize(n * 3);
  st.depth_raw.resize(n);
  mjr_readPixels(st.rgb_flip.data(), options_.depth ? st.depth_raw.data() : nullptr, viewport,
                 &st.con);
  out->width = options_.width;
  out->height = options_.height;
  out->rgb.resize(n * 3);
  const size_t row = static_cast<size_t>(options_.width) * 3;
  for (int y = 0; y < options_.height; ++y)
    std::copy_n(st.rgb_flip.data() + (options_.height - 1 - y) * row, row,
                out->rgb.data() + y * row);
  if (options_.depth) {
    // OpenGL depth is non-linear in [0, 1]; convert to metric distance.
    const double extent = s.m->stat.extent;
    const double znear = s.m->vis.map.znear * extent, zfar = s.m->vis.map.zfar * extent;
    out->depth_mm.resize(n);
    for (int y = 0; y < options_.height; ++y) {
      for (int x = 0; x < options_.width; ++x) {
        const double z = st.depth_raw[(options_.height - 1 - y) * options_.width + x];
        double mm = 0;
        if (z < 1.0) mm = 1000.0 * znear * zfar / (zfar - z * (zfar - znear));
        out->depth_mm[y * options_.width + x] =
            static_cast<uint16_t>(std::clamp(std::lround(mm), 0l, 65535l));
      }
    }
  } else {
    out->depth_mm.clear();
  }
  return Status::Ok();
}

}  // namespace wla3::g1sim
