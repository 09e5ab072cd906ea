#include "ik.h"

#include <ceres/ceres.h>

#include <cmath>

namespace wla3::g1sim {
namespace {

// Residual: 3 position, 3 orientation (axis-angle of R_target^T R), 7 regularisation.
struct ArmResidual {
  const Sim::Impl* sim;
  mjData* d;
  int arm;
  const double* pos;
  const double* rot;
  const double* seed;
  IkOptions options;

  bool operator()(const double* q, double* r) const {
    for (int j = 0; j < 7; ++j) d->qpos[sim->joint_qpos[arm * 7 + j]] = q[j];
    mj_kinematics(sim->m, d);
    const int site = sim->tcp_site[arm];
    const mjtNum* p = d->site_xpos + 3 * site;
    const mjtNum* R = d->site_xmat + 9 * site;
    for (int i = 0; i < 3; ++i) r[i] = p[i] - pos[i];
    // E = Rt^T R; the rotation error vector is the axis-angle of E, approximated by the
    // skew part (exact enough near the solution, smooth everywhere).
    double E[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        E[3 * i + j] = rot[0 + i] * R[0 + j] + rot[3 + i] * R[3 + j] + rot[6 + i] * R[6 + j];
    const double w = 0.5 * options.rot_weight;
    r[3] = w * (E[7] - E[5]);
    r[4] = w * (E[2] - E[6]);
    r[5] = w * (E[3] - E[1]);
    for (int j = 0; j < 7; ++j) r[6 + j] = options.reg_weight * (q[j] - seed[j]);
    return true;
  }
};

double RotationAngle(const double* A, const mjtNum* B) {
  double tr = 0;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) tr += A[3 * k + i] * B[3 * k + i];
  return std::acos(std::clamp((tr - 1) / 2, -1.0, 1.0));
}

}  // namespace

ArmIk::ArmIk(const Sim::Impl& sim) : sim_(sim), d_(mj_makeData(sim.m)) {
  mju_copy(d_->qpos, sim.d->qpos, sim.m->nq);
}
ArmIk::~ArmIk() { mj_deleteData(d_); }

void ArmIk::Forward(int arm, const ArmJoints& q, double pos[3], double rot[9]) {
  for (int j = 0; j < 7; ++j) d_->qpos[sim_.joint_qpos[arm * 7 + j]] = q[j];
  mj_kinematics(sim_.m, d_);
  mju_copy3(pos, d_->site_xpos + 3 * sim_.tcp_site[arm]);
  mju_copy(rot, d_->site_xmat + 9 * sim_.tcp_site[arm], 9);
}

IkResult ArmIk::Solve(int arm, const double pos[3], const double rot[9], const ArmJoints& seed,
                      const IkOptions& options) {
  IkResult out;
  out.q = seed;
  for (int j = 0; j < 7; ++j)
    out.q[j] = std::clamp(out.q[j], sim_.low[arm * 7 + j] + 1e-6, sim_.high[arm * 7 + j] - 1e-6);
  ceres::Problem::Options popts;
  popts.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(popts);
  auto* functor = new ArmResidual{&sim_, d_, arm, pos, rot, seed.data(), options};
  auto* cost = new ceres::NumericDiffCostFunction<ArmResidual, ceres::CENTRAL, 13, 7>(functor);
  problem.AddResidualBlock(cost, nullptr, out.q.data());
  for (int j = 0; j < 7; ++j) {
    problem.SetParameterLowerBound(out.q.data(), j, sim_.low[arm * 7 + j]);
    problem.SetParameterUpperBound(out.q.data(), j, sim_.high[arm * 7 + j]);
  }
  ceres::Solver::Options sopts;
  sopts.linear_solver_type = ceres::DENSE_QR;
  sopts.max_num_iterations = options.max_iterations;
  sopts.function_tolerance = 1e-12;
  sopts.gradient_tolerance = 1e-12;
  sopts.parameter_tolerance = 1e-10;
  sopts.num_threads = 1;
  sopts.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(sopts, &problem, &summary);
  double p[3], R[9];
  Forward(arm, out.q, p, R);
  out.pos_err = std::sqrt((p[0] - pos[0]) * (p[0] - pos[0]) + (p[1] - pos[1]) * (p[1] - pos[1]) +
                          (p[2] - pos[2]) * (p[2] - pos[2]));
  out.rot_err = RotationAngle(rot, R);
  out.ok = out.pos_err < options.pos_tol && out.rot_err < options.rot_tol;
  return out;
}

}  // namespace wla3::g1sim
