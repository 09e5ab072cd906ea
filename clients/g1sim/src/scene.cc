#include "wla3/g1sim/scene.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "wla3/catalogue/embodiment.h"
#include "wla3/common/hash.h"

namespace wla3::g1sim {
namespace {

// SplitMix64: small, fast and identical on every platform (std:: distributions are not).
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  uint64_t Next() {
    uint64_t z = (s_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(Next() >> 11) * 0x1.0p-53;
  }
  bool Coin(double p = 0.5) { return Uniform(0, 1) < p; }
  int Int(int n) { return static_cast<int>(Next() % static_cast<uint64_t>(n)); }

 private:
  uint64_t s_;
};

Vec3 HueToRgb(double h, double s, double v) {
  const double c = v * s, hp = std::fmod(h, 1.0) * 6.0;
  const double x = c * (1 - std::fabs(std::fmod(hp, 2.0) - 1));
  Vec3 rgb{};
  if (hp < 1)
    rgb = {c, x, 0};
  else if (hp < 2)
    rgb = {x, c, 0};
  else if (hp < 3)
    rgb = {0, c, x};
  else if (hp < 4)
    rgb = {0, x, c};
  else if (hp < 5)
    rgb = {x, 0, c};
  else
    rgb = {c, 0, x};
  const double m = v - c;
  return {rgb[0] + m, rgb[1] + m, rgb[2] + m};
}

// printf into a std::string; the model text is built from many small pieces.
template <typename... Args>
std::string F(const char* fmt, Args... args) {
  char buf[1024];
  std::snprintf(buf, sizeof(buf), fmt, args...);
  return buf;
}

std::string V3(const Vec3& v) { return F("%.5f %.5f %.5f", v[0], v[1], v[2]); }

}  // namespace

Status ModelOptions::Validate() const {
  if (render_width < 8 || render_width > 2048 || render_height < 8 || render_height > 2048)
    return Status::InvalidArgument("ModelOptions: render size must be within 8..2048, got " +
                                   std::to_string(render_width) + "x" +
                                   std::to_string(render_height));
  if (!(timestep > 0 && timestep <= 0.005))
    return Status::InvalidArgument("ModelOptions: timestep must be in (0, 0.005] s");
  return Status::Ok();
}

// Long by design: each task's geometry and then every draw of the scene from one Rng,
// in the order drawn. That order is part of what a seed means (recorded episodes and
// eval seeds name scenes by it), so it stays readable in one place.
SceneSpec MakeScene(Task task, Setting setting, Family family, uint64_t seed) {
  SceneSpec s;
  s.task = task;
  s.setting = setting;
  s.family = family;
  s.seed = seed;
  // Family is not hashed: the same seed gives the same scene for every family, so g1,
  // human and umi episodes of one seed show the same task instance.
  Rng rng(Hash64(F("scene/%d/%d/%llu", static_cast<int>(task), static_cast<int>(setting),
                   static_cast<unsigned long long>(seed))));
  const bool spatial = setting == Setting::kSpatial;
  const double top = Geometry::kTableTop;

  switch (task) {
    case Task::kEraser:
      s.object_name = "eraser", s.object_half = {0.026, 0.012, 0.012};
      s.object_rgb = {0.95, 0.55, 0.6};
      break;
    case Task::kCharger:
      s.object_name = "charger", s.object_half = {0.024, 0.019, 0.014};
      s.object_rgb = {0.93, 0.93, 0.9};
      break;
    case Task::kPencilCase:
      s.object_name = "pencil_case", s.object_half = {0.085, 0.026, 0.022};
      s.object_rgb = {0.2, 0.35, 0.8};
      break;
    case Task::kStapler:
      s.object_name = "stapler", s.object_half = {0.065, 0.02, 0.024};
      s.object_rgb = {0.15, 0.15, 0.17};
      break;
    case Task::kBook:
      s.object_name = "book", s.object_half = {0.055, 0.016, 0.07};
      s.object_rgb = {0.7, 0.12, 0.1};
      break;
    case Task::kTrash:
      s.object_name = "trash", s.object_half = {0.024, 0.024, 0.024};
      s.object_sphere = true;
      s.object_rgb = {0.9, 0.9, 0.85};
      break;
  }

  s.mirrored = spatial && rng.Coin();
  s.shelf_pos = {0.665, 0.0, top + Geometry::kShelfHeight};
  if (spatial)
    s.shelf_pos[0] += rng.Uniform(-0.015, 0.015), s.shelf_pos[1] += rng.Uniform(-0.05, 0.05);
  const double rack_y = (s.mirrored ? -1 : 1) * 0.335, bin_y = -1.1 * rack_y;
  s.rack_pos = {0.56, rack_y, top};
  s.bin_pos = {0.58, bin_y, top};
  if (spatial) {
    s.rack_pos[0] += rng.Uniform(-0.03, 0.03);
    s.bin_pos[0] += rng.Uniform(-0.03, 0.03);
  }

  if (task == Task::kBook)
    s.arm = s.rack_pos[1] > 0 ? Arm::kLeft : Arm::kRight;
  else if (task == Task::kTrash)
    s.arm = s.bin_pos[1] > 0 ? Arm::kLeft : Arm::kRight;
  else
    s.arm = rng.Coin() ? Arm::kLeft : Arm::kRight;
  const double side = s.Side();

  // Standard placements are the training distribution; spatial ones reach outside it
  // (closer, further, across the middle, turned further). Draws whose footprint (plus
  // room for the open gripper) overlaps the shelf, bookshelf or bin are redrawn.
  const double rack_half_y = Geometry::kRackSlots * (Geometry::kRackSlotWidth + 0.01) / 2 + 0.01;
  auto clear_of = [&](double x, double y, double r, const Vec3& c, double hx, double hy) {
    return std::fabs(x - c[0]) > hx + r || std::fabs(y - c[1]) > hy + r;
  };
  for (int attempt = 0; attempt < 200; ++attempt) {
    if (spatial) {
      s.object_pos = {rng.Uniform(0.34, 0.52), side * rng.Uniform(-0.02, 0.30), 0};
      s.object_yaw = rng.Uniform(-1.1, 1.1);
    } else {
      s.object_pos = {rng.Uniform(0.37, 0.48), side * rng.Uniform(0.08, 0.22), 0};
      s.object_yaw = rng.Uniform(-0.4, 0.4);
    }
    const double r = std::hypot(s.object_half[0], s.object_half[1]) + 0.05;
    const double x = s.object_pos[0], y = s.object_pos[1];
    if (clear_of(x, y, r, s.rack_pos, Geometry::kRackHalfX + 0.01, rack_half_y) &&
        clear_of(x, y, r, s.bin_pos, Geometry::kBinHalf + 0.01, Geometry::kBinHalf + 0.01) &&
        clear_of(x, y, r - 0.03, s.shelf_pos, Geometry::kShelfHalfX, Geometry::kShelfHalfY))
      break;
  }
  if (task == Task::kBook) s.object_yaw *= 0.5;  // a standing book turned far would topple
  s.object_pos[2] = top + s.object_half[2];

  switch (task) {
    case Task::kBook: {
      s.rack_slot = rng.Int(Geometry::kRackSlots);
      const double pitch = Geometry::kRackSlotWidth + 0.01;
      s.target_pos = {s.rack_pos[0], s.rack_pos[1] + (s.rack_slot - 1) * pitch,
                      top + 0.012 + s.object_half[2]};
      s.target_yaw = 0;
      break;
    }
    case Task::kTrash:
      s.target_pos = {s.bin_pos[0], s.bin_pos[1], top + Geometry::kBinWall + 0.05};
      s.target_yaw = 0;
      break;
    default:
      s.target_pos = {s.shelf_pos[0] - 0.01 + rng.Uniform(-0.02, 0.02),
                      s.shelf_pos[1] + side * rng.Uniform(0.04, 0.12),
                      s.shelf_pos[2] + s.object_half[2]};
      s.target_yaw = rng.Uniform(-0.3, 0.3);
      break;
  }

  s.lift = rng.Uniform(0.03, 0.07);
  s.head_yaw = rng.Uniform(-0.03, 0.03);
  s.head_pitch = rng.Uniform(0.82, 0.88);

  if (setting == Setting::kIllumination) {
    const double intensity = rng.Uniform(0.15, 1.3);
    const Vec3 tint = HueToRgb(rng.Uniform(0, 1), rng.Uniform(0.2, 0.7), 1.0);
    for (int i = 0; i < 3; ++i) s.light_diffuse[i] = intensity * tint[i];
    s.light_dir = {rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1.0, -0.25)};
    const double amb = rng.Uniform(0.03, 0.45);
    const Vec3 amb_tint = HueToRgb(rng.Uniform(0, 1), rng.Uniform(0.0, 0.5), 1.0);
    for (int i = 0; i < 3; ++i) s.ambient[i] = amb * amb_tint[i];
  } else {
    s.light_dir = {0.3 + rng.Uniform(-0.1, 0.1), 0.2 + rng.Uniform(-0.1, 0.1), -1.0};
    const double d = 0.7 + rng.Uniform(-0.05, 0.05);
    s.light_diffuse = {d, d, d};
    s.ambient = {0.25, 0.25, 0.25};
  }

  if (setting == Setting::kBackground) {
    // Unseen tablecloths: saturated colours and patterns never used by the other settings.
    static const char* kBuiltins[] = {"checker", "gradient", "flat"};
    static const char* kMarks[] = {"edge", "cross", "random"};
    s.cloth_builtin = kBuiltins[rng.Int(3)];
    s.cloth_mark = kMarks[rng.Int(3)];
    const double h = rng.Uniform(0, 1);
    s.cloth_rgb1 = HueToRgb(h, rng.Uniform(0.6, 1.0), rng.Uniform(0.5, 0.95));
    s.cloth_rgb2 =
        HueToRgb(h + rng.Uniform(0.25, 0.75), rng.Uniform(0.5, 1.0), rng.Uniform(0.2, 0.8));
    s.cloth_repeat = rng.Uniform(2, 12);
    s.cloth_random = s.cloth_mark == std::string("random") ? rng.Uniform(0.05, 0.4) : 0;
  } else {
    // The three tablecloths of the training distribution (muted, seen in standard).
    switch (rng.Int(3)) {
      case 0:
        s.cloth_builtin = "checker", s.cloth_mark = "none";
        s.cloth_rgb1 = {0.82, 0.78, 0.68}, s.cloth_rgb2 = {0.74, 0.70, 0.60};
        s.cloth_repeat = 6;
        break;
      case 1:
        s.cloth_builtin = "flat", s.cloth_mark = "none";
        s.cloth_rgb1 = {0.62, 0.66, 0.72}, s.cloth_rgb2 = {0.62, 0.66, 0.72};
        s.cloth_repeat = 1;
        break;
      default:
        s.cloth_builtin = "gradient", s.cloth_mark = "none";
        s.cloth_rgb1 = {0.70, 0.76, 0.66}, s.cloth_rgb2 = {0.56, 0.62, 0.52};
        s.cloth_repeat = 1;
        break;
    }
  }
  return s;
}

namespace {

// Collision classes: scene and objects (1) collide with everything; robot geoms (2)
// collide with the scene and objects but not with each other.
constexpr const char* kScene = "contype=\"1\" conaffinity=\"1\"";
constexpr const char* kRobot = "contype=\"2\" conaffinity=\"1\" density=\"300\"";
constexpr const char* kVisual = "contype=\"0\" conaffinity=\"0\" density=\"0\"";
// Robot shells that do not collide but weigh something (a body needs mass).
constexpr const char* kShell = "contype=\"0\" conaffinity=\"0\" density=\"300\"";

// Geom groups (rendering): 0 scene and objects, 2 UMI handle, 3 robot body and arms,
// 4 robot grippers, 5 human hand. The renderer shows a subset per family.
void WriteArm(std::ostringstream& x, const SceneSpec& s, bool left) {
  const char* p = left ? "l" : "r";
  const double sy = left ? 1 : -1;
  const char* cam = left ? "hand_left" : "hand_right";
  const char* white = "rgba=\"0.92 0.92 0.94 1\"";
  const char* dark = "rgba=\"0.22 0.23 0.26 1\"";
  const char* skin = "rgba=\"0.87 0.68 0.56 1\"";
  const double ua = Geometry::kUpperArm, fa = Geometry::kForearm;
  x << F("<body name=\"%s_shoulder\" pos=\"%.3f %.3f %.3f\">", p, Geometry::kShoulderX,
         sy * Geometry::kShoulderY, Geometry::kShoulderZ - 0.55);
  x << F("<geom type=\"sphere\" size=\"0.055\" group=\"3\" %s %s/>", kShell, dark);
  // Joint j (1-based, as named) with axis `axis` and the catalogue's range.
  auto joint = [&](int j, const char* axis) {
    const catalogue::JointRange& r = catalogue::kG1ArmJointRange[j - 1];
    x << F("<joint name=\"%s_j%d\" axis=\"%s\" range=\"%g %g\"/>", p, j, axis, r.low, r.high);
  };
  joint(1, "0 1 0");
  joint(2, "1 0 0");
  joint(3, "0 0 1");
  x << F("<geom type=\"capsule\" fromto=\"0 0 0 0 0 %.3f\" size=\"0.042\" group=\"3\" %s %s/>", -ua,
         kRobot, white);
  x << F("<body name=\"%s_elbow\" pos=\"0 0 %.3f\">", p, -ua);
  joint(4, "0 1 0");
  x << F("<geom type=\"sphere\" size=\"0.045\" group=\"3\" %s %s/>", kShell, dark);
  x << F("<geom type=\"capsule\" fromto=\"0 0 0 0 0 %.3f\" size=\"0.036\" group=\"3\" %s %s/>", -fa,
         kRobot, white);
  // The human forearm: skin over the robot forearm, shown only for the human family.
  x << F("<geom type=\"capsule\" fromto=\"0 0 -0.06 0 0 %.3f\" size=\"0.032\" group=\"5\" %s %s/>",
         -fa, kVisual, skin);
  x << F("<body name=\"%s_wrist\" pos=\"0 0 %.3f\">", p, -fa);
  joint(5, "0 0 1");
  joint(6, "0 1 0");
  x << F("<geom type=\"sphere\" size=\"0.036\" group=\"3\" %s %s/>", kShell, dark);
  x << F("<body name=\"%s_hand\" pos=\"0 0 -0.05\">", p);
  joint(7, "0 0 1");
  x << F(
      "<geom name=\"%s_palm\" type=\"box\" size=\"0.028 0.05 0.02\" pos=\"0 0 -0.02\" "
      "group=\"4\" %s %s/>",
      p, kRobot, dark);
  x << F("<camera name=\"%s\" pos=\"-0.075 0 0.015\" zaxis=\"-0.5 0 1\" fovy=\"75\"/>", cam);
  x << F("<site name=\"%s_tcp\" pos=\"0 0 -0.07\" size=\"0.005\" rgba=\"1 0 0 0\"/>", p);
  // UMI: a hand-held gripper's grip and trigger above the palm.
  x << "<geom type=\"cylinder\" fromto=\"0 0 0.0 -0.02 0 0.14\" size=\"0.018\" group=\"2\" "
    << kVisual << " rgba=\"0.3 0.3 0.32 1\"/>";
  x << "<geom type=\"box\" size=\"0.012 0.008 0.02\" pos=\"0.02 0 0.05\" group=\"2\" " << kVisual
    << " rgba=\"0.9 0.5 0.1 1\"/>";
  // Human hand: palm and knuckles (fingers follow the gripper fingers below).
  x << "<geom type=\"ellipsoid\" size=\"0.035 0.05 0.03\" pos=\"0 0 -0.01\" group=\"5\" " << kVisual
    << " " << skin << "/>";
  for (int f = 0; f < 2; ++f) {
    const double fy = f == 0 ? 1 : -1;
    x << F("<body name=\"%s_finger_%c\" pos=\"0 0 -0.04\">", p, f == 0 ? 'a' : 'b');
    x << F(
        "<joint name=\"%s_finger_%c\" type=\"slide\" axis=\"0 %.0f 0\" range=\"0 %g\" "
        "damping=\"4\" armature=\"0.01\"/>",
        p, f == 0 ? 'a' : 'b', fy, catalogue::kG1FingerTravel);
    x << F(
        "<geom name=\"%s_pad_%c\" type=\"box\" size=\"0.01 0.006 0.02\" pos=\"0 %.3f -0.02\" "
        "group=\"4\" friction=\"1.5 0.02 0.002\" %s rgba=\"0.35 0.36 0.4 1\"/>",
        p, f == 0 ? 'a' : 'b', fy * 0.006, kRobot);
    x << F(
        "<geom type=\"capsule\" fromto=\"0 %.3f 0.0 0 %.3f -0.04\" size=\"0.009\" group=\"5\" "
        "%s %s/>",
        fy * 0.009, fy * 0.009, kVisual, skin);
    x << "</body>";
  }
  x << "</body></body></body></body>";
}

void Box(std::ostringstream& x, const char* name, const Vec3& pos, const Vec3& half,
         const char* rgba, const char* extra = "") {
  x << F("<geom name=\"%s\" type=\"box\" pos=\"%s\" size=\"%s\" rgba=\"%s\" %s %s/>", name,
         V3(pos).c_str(), V3(half).c_str(), rgba, kScene, extra);
}

// The third-person camera of rollout videos (kOverviewCamera): in front of the table
// and to the robot's right, looking back at the robot and the whole table top. People
// watch it; no observation is rendered from it.
std::string OverviewCamera() {
  const Vec3 eye = {1.55, -0.95, 1.5}, target = {0.5, 0.0, 0.82};
  Vec3 f{};
  for (int i = 0; i < 3; ++i) f[i] = target[i] - eye[i];
  // x: right = f × up; y: up' = x × f (MuJoCo cameras look along their -z).
  Vec3 x = {f[1], -f[0], 0};
  const Vec3 y = {x[1] * f[2] - x[2] * f[1], x[2] * f[0] - x[0] * f[2], x[0] * f[1] - x[1] * f[0]};
  return F("<camera name=\"%s\" pos=\"%s\" xyaxes=\"%s %s\" fovy=\"52\"/>", kOverviewCamera,
           V3(eye).c_str(), V3(x).c_str(), V3(y).c_str());
}

}  // namespace

// Long by design: one MJCF document written top to bottom in the order MuJoCo reads it
// (options, assets, the robot, the table and objects, cameras, actuators), so the XML can
// be read against the function line by line.
std::string BuildMjcf(const SceneSpec& s, const ModelOptions& o) {
  std::ostringstream x;
  const double top = Geometry::kTableTop;
  x << "<mujoco model=\"wla3_g1_tabletop\">";
  x << "<compiler angle=\"radian\" autolimits=\"true\"/>";
  x << F(
      "<option timestep=\"%.6f\" integrator=\"Euler\" cone=\"pyramidal\" "
      "impratio=\"1\"/>",
      o.timestep);
  x << F(
      "<visual><global offwidth=\"%d\" offheight=\"%d\"/>"
      "<headlight ambient=\"%s\" diffuse=\"0.15 0.15 0.15\" specular=\"0 0 0\"/>"
      "<map znear=\"0.01\" zfar=\"50\"/><quality shadowsize=\"0\"/></visual>",
      std::max(o.render_width, 64), std::max(o.render_height, 64), V3(s.ambient).c_str());
  x << "<statistic extent=\"2\" center=\"0.5 0 0.8\"/>";
  x << "<default><joint damping=\"20\" armature=\"0.05\"/>"
       "<geom solref=\"0.01 1\" solimp=\"0.9 0.95 0.001\"/></default>";
  x << "<asset>";
  x << F(
      "<texture name=\"cloth\" type=\"2d\" builtin=\"%s\" mark=\"%s\" rgb1=\"%s\" rgb2=\"%s\" "
      "markrgb=\"%s\" random=\"%.3f\" width=\"128\" height=\"128\"/>",
      s.cloth_builtin.c_str(), s.cloth_mark.c_str(), V3(s.cloth_rgb1).c_str(),
      V3(s.cloth_rgb2).c_str(), V3(s.cloth_rgb2).c_str(), s.cloth_random);
  x << F("<material name=\"cloth\" texture=\"cloth\" texrepeat=\"%.2f %.2f\"/>", s.cloth_repeat,
         s.cloth_repeat);
  x << "<texture name=\"floor\" type=\"2d\" builtin=\"checker\" rgb1=\"0.45 0.45 0.47\" "
       "rgb2=\"0.4 0.4 0.42\" width=\"64\" height=\"64\"/>"
       "<material name=\"floor\" texture=\"floor\" texrepeat=\"8 8\"/>";
  x << "</asset>";

  x << "<worldbody>";
  x << F(
      "<light directional=\"true\" pos=\"0.5 0 3\" dir=\"%s\" diffuse=\"%s\" "
      "specular=\"0.1 0.1 0.1\" castshadow=\"false\"/>",
      V3(s.light_dir).c_str(), V3(s.light_diffuse).c_str());
  x << OverviewCamera();
  x << "<geom name=\"floor\" type=\"plane\" size=\"4 4 0.1\" material=\"floor\" " << kScene << "/>";
  x << "<geom name=\"wall\" type=\"box\" pos=\"1.9 0 1.2\" size=\"0.05 3 1.2\" "
       "rgba=\"0.78 0.8 0.82 1\" contype=\"0\" conaffinity=\"0\"/>";
  // Table: a cloth-covered top on four legs.
  const double cx = (Geometry::kTableXMin + Geometry::kTableXMax) / 2;
  const double hx = (Geometry::kTableXMax - Geometry::kTableXMin) / 2;
  x << F(
      "<geom name=\"table\" type=\"box\" pos=\"%.4f 0 %.4f\" size=\"%.4f %.4f 0.02\" "
      "material=\"cloth\" %s/>",
      cx, top - 0.02, hx, Geometry::kTableHalfY, kScene);
  for (int i = 0; i < 4; ++i) {
    const double lx = cx + (i & 1 ? hx - 0.04 : -hx + 0.04);
    const double ly = (i & 2 ? 1 : -1) * (Geometry::kTableHalfY - 0.04);
    x << F(
        "<geom type=\"box\" pos=\"%.3f %.3f %.3f\" size=\"0.025 0.025 %.3f\" "
        "rgba=\"0.4 0.3 0.2 1\" %s/>",
        lx, ly, (top - 0.04) / 2, (top - 0.04) / 2, kVisual);
  }
  // Shelf: a board on four posts, standing on the table.
  {
    const Vec3& p = s.shelf_pos;
    Box(x, "shelf", {p[0], p[1], p[2] - 0.01}, {Geometry::kShelfHalfX, Geometry::kShelfHalfY, 0.01},
        "0.55 0.38 0.22 1");
    for (int i = 0; i < 4; ++i) {
      const double lx = p[0] + (i & 1 ? 1 : -1) * (Geometry::kShelfHalfX - 0.012);
      const double ly = p[1] + (i & 2 ? 1 : -1) * (Geometry::kShelfHalfY - 0.012);
      Box(x, F("shelf_post%d", i).c_str(), {lx, ly, top + (Geometry::kShelfHeight - 0.02) / 2},
          {0.01, 0.01, (Geometry::kShelfHeight - 0.02) / 2}, "0.45 0.3 0.18 1");
    }
  }
  // Bookshelf: a base with dividers that make kRackSlots upright slots, and a back.
  {
    const Vec3& p = s.rack_pos;
    const double pitch = Geometry::kRackSlotWidth + 0.01;
    const double half_y = Geometry::kRackSlots * pitch / 2 + 0.005;
    Box(x, "rack_base", {p[0], p[1], top + 0.006}, {Geometry::kRackHalfX, half_y, 0.006},
        "0.35 0.25 0.18 1");
    for (int i = 0; i <= Geometry::kRackSlots; ++i) {
      const double dy = p[1] - Geometry::kRackSlots * pitch / 2 + i * pitch;
      Box(x, F("rack_divider%d", i).c_str(),
          {p[0], dy, top + 0.012 + Geometry::kRackDividerHeight / 2},
          {Geometry::kRackHalfX, 0.005, Geometry::kRackDividerHeight / 2}, "0.42 0.3 0.2 1");
    }
    Box(x, "rack_back", {p[0] + Geometry::kRackHalfX + 0.005, p[1], top + 0.012 + 0.09},
        {0.005, half_y, 0.09}, "0.38 0.27 0.19 1");
    // Books already standing in the other slots.
    for (int i = 0; i < Geometry::kRackSlots; ++i) {
      if (s.task == Task::kBook && i == s.rack_slot) continue;
      if (s.task != Task::kBook && i == 1) continue;
      const double dy = p[1] + (i - 1) * pitch;
      Box(x, F("rack_book%d", i).c_str(), {p[0], dy, top + 0.012 + 0.075}, {0.055, 0.015, 0.075},
          i == 0 ? "0.15 0.4 0.2 1" : "0.2 0.25 0.6 1");
    }
  }
  // Bin: an open box.
  {
    const Vec3& p = s.bin_pos;
    const double h = Geometry::kBinHalf, w = Geometry::kBinWall, t = 0.006;
    const char* c = "0.25 0.45 0.3 1";
    Box(x, "bin_floor", {p[0], p[1], top + t / 2}, {h + t, h + t, t / 2}, c);
    Box(x, "bin_wall0", {p[0] + h + t / 2, p[1], top + w / 2}, {t / 2, h + t, w / 2}, c);
    Box(x, "bin_wall1", {p[0] - h - t / 2, p[1], top + w / 2}, {t / 2, h + t, w / 2}, c);
    Box(x, "bin_wall2", {p[0], p[1] + h + t / 2, top + w / 2}, {h, t / 2, w / 2}, c);
    Box(x, "bin_wall3", {p[0], p[1] - h - t / 2, top + w / 2}, {h, t / 2, w / 2}, c);
  }

  // The task object.
  {
    const Vec3& p = s.object_pos;
    x << F("<body name=\"object\" pos=\"%s\" quat=\"%.6f 0 0 %.6f\"><freejoint name=\"object\"/>",
           V3(p).c_str(), std::cos(s.object_yaw / 2), std::sin(s.object_yaw / 2));
    const std::string rgba =
        F("%.3f %.3f %.3f 1", s.object_rgb[0], s.object_rgb[1], s.object_rgb[2]);
    if (s.object_sphere) {
      x << F(
          "<geom name=\"object\" type=\"sphere\" size=\"%.4f\" rgba=\"%s\" density=\"150\" "
          "friction=\"1.2 0.02 0.002\" %s/>",
          s.object_half[0], rgba.c_str(), kScene);
      // Crumpled paper: a few lumps.
      x << F(
          "<geom type=\"ellipsoid\" size=\"0.016 0.012 0.014\" pos=\"0.012 0.008 0.01\" "
          "rgba=\"%s\" %s/>",
          rgba.c_str(), kVisual);
      x << F(
          "<geom type=\"ellipsoid\" size=\"0.014 0.015 0.011\" pos=\"-0.01 -0.012 -0.006\" "
          "rgba=\"0.82 0.82 0.78 1\" %s/>",
          kVisual);
    } else {
      x << F(
          "<geom name=\"object\" type=\"box\" size=\"%s\" rgba=\"%s\" density=\"900\" "
          "friction=\"1.2 0.02 0.002\" %s/>",
          V3(s.object_half).c_str(), rgba.c_str(), kScene);
      const Vec3& h = s.object_half;
      switch (s.task) {
        case Task::kEraser:  // paper sleeve
          x << F(
              "<geom type=\"box\" size=\"%.4f %.4f %.4f\" pos=\"-0.008 0 0\" "
              "rgba=\"0.2 0.4 0.85 1\" %s/>",
              h[0] * 0.55, h[1] + 0.0008, h[2] + 0.0008, kVisual);
          break;
        case Task::kCharger:  // prongs
          x << F(
              "<geom type=\"box\" size=\"0.008 0.003 0.002\" pos=\"%.4f 0.007 0\" "
              "rgba=\"0.8 0.8 0.75 1\" %s/>",
              h[0] + 0.008, kVisual);
          x << F(
              "<geom type=\"box\" size=\"0.008 0.003 0.002\" pos=\"%.4f -0.007 0\" "
              "rgba=\"0.8 0.8 0.75 1\" %s/>",
              h[0] + 0.008, kVisual);
          break;
        case Task::kPencilCase:  // zip
          x << F(
              "<geom type=\"box\" size=\"%.4f 0.003 0.001\" pos=\"0 0 %.4f\" "
              "rgba=\"0.9 0.85 0.2 1\" %s/>",
              h[0] * 0.95, h[2] + 0.0005, kVisual);
          break;
        case Task::kStapler:  // metal top strip
          x << F(
              "<geom type=\"box\" size=\"%.4f %.4f 0.002\" pos=\"0.005 0 %.4f\" "
              "rgba=\"0.75 0.1 0.1 1\" %s/>",
              h[0] * 0.9, h[1] * 0.8, h[2] + 0.001, kVisual);
          break;
        case Task::kBook:  // pages
          x << F(
              "<geom type=\"box\" size=\"%.4f %.4f %.4f\" pos=\"0.004 0 0\" "
              "rgba=\"0.95 0.93 0.85 1\" %s/>",
              h[0] - 0.002, h[1] - 0.002, h[2] - 0.003, kVisual);
          x << F(
              "<geom type=\"box\" size=\"0.003 %.4f %.4f\" pos=\"%.4f 0 0\" "
              "rgba=\"%s\" %s/>",
              h[1], h[2], -h[0], rgba.c_str(), kVisual);
          break;
        default:
          break;
      }
    }
    x << "</body>";
  }

  // The robot: fixed wheeled base, lift, head with the primary camera, two arms.
  x << "<body name=\"base\" pos=\"0 0 0\">";
  x << "<geom type=\"box\" size=\"0.22 0.26 0.1\" pos=\"0 0 0.16\" group=\"3\" " << kShell
    << " rgba=\"0.22 0.23 0.26 1\"/>";
  for (int i = 0; i < 4; ++i)
    x << F(
        "<geom type=\"cylinder\" size=\"0.06 0.025\" pos=\"%.2f %.2f 0.06\" "
        "euler=\"1.5708 0 0\" group=\"3\" %s rgba=\"0.1 0.1 0.1 1\"/>",
        i & 1 ? 0.15 : -0.15, i & 2 ? 0.27 : -0.27, kShell);
  x << "<geom type=\"cylinder\" size=\"0.06 0.17\" pos=\"0 0 0.43\" group=\"3\" " << kShell
    << " rgba=\"0.6 0.6 0.62 1\"/>";
  x << "<body name=\"torso\" pos=\"0 0 0.55\">";
  x << "<joint name=\"lift\" type=\"slide\" axis=\"0 0 1\" range=\"0 0.2\" damping=\"500\" "
       "armature=\"2\"/>";
  x << "<geom type=\"box\" size=\"0.09 0.17 0.26\" pos=\"-0.02 0 0.3\" group=\"3\" " << kShell
    << " rgba=\"0.92 0.92 0.94 1\"/>";
  x << "<body name=\"neck\" pos=\"0.02 0 0.62\">";
  x << "<inertial pos=\"0 0 0\" mass=\"0.3\" diaginertia=\"0.001 0.001 0.001\"/>";
  x << "<joint name=\"head_yaw\" axis=\"0 0 1\" range=\"-1.5 1.5\"/>";
  x << "<body name=\"head\" pos=\"0 0 0.08\">";
  x << "<joint name=\"head_pitch\" axis=\"0 1 0\" range=\"-0.5 1.2\"/>";
  x << "<geom type=\"box\" size=\"0.07 0.09 0.07\" group=\"3\" " << kShell
    << " rgba=\"0.92 0.92 0.94 1\"/>";
  x << "<geom type=\"box\" size=\"0.005 0.07 0.03\" pos=\"0.07 0 0.005\" group=\"3\" " << kShell
    << " rgba=\"0.05 0.05 0.08 1\"/>";
  x << "<camera name=\"head\" pos=\"0.08 0 0\" xyaxes=\"0 -1 0 0 0 1\" fovy=\"78\"/>";
  x << "</body></body>";
  WriteArm(x, s, true);
  WriteArm(x, s, false);
  x << "</body></body>";
  x << "</worldbody>";

  x << "<equality>"
       "<weld name=\"grasp_l\" body1=\"l_hand\" body2=\"object\" active=\"false\" "
       "solref=\"0.01 1\"/>"
       "<weld name=\"grasp_r\" body1=\"r_hand\" body2=\"object\" active=\"false\" "
       "solref=\"0.01 1\"/></equality>";

  x << "<actuator>";
  x << "<position name=\"lift\" joint=\"lift\" kp=\"20000\"/>";
  x << "<position name=\"head_yaw\" joint=\"head_yaw\" kp=\"60\"/>";
  x << "<position name=\"head_pitch\" joint=\"head_pitch\" kp=\"60\"/>";
  for (const char* p : {"l", "r"}) {
    for (int j = 1; j <= 7; ++j)
      x << F("<position name=\"%s_j%d\" joint=\"%s_j%d\" kp=\"%d\"/>", p, j, p, j,
             j <= 4 ? 900 : 300);
    for (const char* f : {"a", "b"})
      x << F(
          "<position name=\"%s_finger_%s\" joint=\"%s_finger_%s\" kp=\"400\" "
          "forcerange=\"-25 25\"/>",
          p, f, p, f);
  }
  x << "</actuator></mujoco>";
  return x.str();
}

}  // namespace wla3::g1sim
