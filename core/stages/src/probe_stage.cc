#include "wla3/stages/probe_stage.h"

// GCC 12 reports its own AVX-512 intrinsics (_mm512_undefined_pd, reached through
// Eigen's double-precision kernels) as uninitialised where they are instantiated, i.e.
// in this file; the warning is about the compiler's header, not this code.
#pragma GCC diagnostic ignored "-Wuninitialized"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bar_chart.h"
#include "wla3/common/check.h"
#include "wla3/stages/annotate_stage.h"
#include "wla3/stages/probe_split.h"
#include "wla3/stages/wlam_stage.h"
#include "wla3/tensor/rng.h"

namespace wla3::stages {

namespace {

using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rows of `set` whose label is in `classes` (all rows when classes is empty), as a
// matrix, with their class positions.
void Select(const ProbeSet& set, const std::vector<int>& classes, Matrix* x, std::vector<int>* y) {
  std::vector<size_t> rows;
  y->clear();
  for (size_t i = 0; i < set.label.size(); ++i) {
    auto it = std::find(classes.begin(), classes.end(), set.label[i]);
    if (it == classes.end()) continue;
    rows.push_back(i);
    y->push_back(static_cast<int>(it - classes.begin()));
  }
  x->resize(static_cast<Eigen::Index>(rows.size()), set.dim);
  for (size_t r = 0; r < rows.size(); ++r)
    for (int j = 0; j < set.dim; ++j) (*x)(Eigen::Index(r), j) = set.x[rows[r] * set.dim + j];
}

void Standardise(Matrix* train, Matrix* test) {
  if (train->rows() == 0) return;
  Eigen::RowVectorXd mean = train->colwise().mean();
  Eigen::RowVectorXd sd =
      ((train->rowwise() - mean).array().square().colwise().mean()).sqrt().max(1e-6).matrix();
  *train = ((train->rowwise() - mean).array().rowwise() / sd.array()).matrix();
  if (test->rows() > 0) *test = ((test->rowwise() - mean).array().rowwise() / sd.array()).matrix();
}

// Centres both sets on the training mean and whitens them with the training covariance
// (x -> U diag(1/sqrt(lambda)) of its eigendecomposition; eigenvalues below 1e-6 of the
// largest are floored there, so a dim that never varies is not amplified). An invertible
// linear map leaves a linear probe's function class as it is; it only makes the problem
// well conditioned. With per-dim standardisation, the correlated dims of z_bar needed
// 10,000+ full-batch iterations and the classifier had still not converged.
void Whiten(Matrix* train, Matrix* test) {
  if (train->rows() < 2) return Standardise(train, test);
  Eigen::RowVectorXd mean = train->colwise().mean();
  Matrix centred = train->rowwise() - mean;
  Matrix cov = centred.transpose() * centred / double(train->rows() - 1);
  Eigen::SelfAdjointEigenSolver<Matrix> eig(cov);
  Eigen::VectorXd values = eig.eigenvalues();
  const double floor = std::max(1e-12, 1e-6 * values.maxCoeff());
  Eigen::VectorXd scale = values.cwiseMax(floor).cwiseSqrt().cwiseInverse();
  Matrix map = eig.eigenvectors() * scale.asDiagonal();
  *train = centred * map;
  if (test->rows() > 0) *test = (test->rowwise() - mean) * map;
}

Matrix Targets(const ProbeSet& set) {
  Matrix y(static_cast<Eigen::Index>(set.size()), set.target_dim);
  for (size_t i = 0; i < set.size(); ++i)
    for (int j = 0; j < set.target_dim; ++j)
      y(Eigen::Index(i), j) = set.target[i * set.target_dim + j];
  return y;
}

}  // namespace

double LinearProbeAccuracy(const ProbeSet& train, const ProbeSet& test,
                           const std::vector<int>& classes, const LinearProbeOptions& o) {
  Matrix xtr, xte;
  std::vector<int> ytr, yte;
  Select(train, classes, &xtr, &ytr);
  Select(test, classes, &xte, &yte);
  if (yte.empty() || ytr.empty()) return NAN;
  Whiten(&xtr, &xte);
  const Eigen::Index n = xtr.rows(), d = xtr.cols(), k = static_cast<Eigen::Index>(classes.size());
  Matrix onehot = Matrix::Zero(n, k);
  for (Eigen::Index i = 0; i < n; ++i) onehot(i, ytr[size_t(i)]) = 1.0;
  Matrix w = Matrix::Zero(d, k);
  Eigen::RowVectorXd b = Eigen::RowVectorXd::Zero(k);
  Matrix mw = Matrix::Zero(d, k), vw = Matrix::Zero(d, k);
  Eigen::RowVectorXd mb = b, vb = b;
  const double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  // Full-batch Adam on the mean cross-entropy with decoupled weight decay; zero
  // initialisation makes the result a function of the data alone.
  for (int it = 1; it <= o.iterations; ++it) {
    Matrix logits = (xtr * w).rowwise() + b;
    Eigen::VectorXd mx = logits.rowwise().maxCoeff();
    Matrix p = (logits.colwise() - mx).array().exp().matrix();
    Eigen::VectorXd z = p.rowwise().sum();
    p = (p.array().colwise() / z.array()).matrix();
    Matrix grad = (p - onehot) / double(n);
    Matrix gw = xtr.transpose() * grad;
    Eigen::RowVectorXd gb = grad.colwise().sum();
    mw = beta1 * mw + (1 - beta1) * gw;
    vw = beta2 * vw + (1 - beta2) * gw.cwiseProduct(gw);
    mb = beta1 * mb + (1 - beta1) * gb;
    vb = beta2 * vb + (1 - beta2) * gb.cwiseProduct(gb);
    const double c1 = 1 - std::pow(beta1, it), c2 = 1 - std::pow(beta2, it);
    w *= (1 - o.learning_rate * o.weight_decay);
    w -= (o.learning_rate * (mw / c1).array() / ((vw / c2).array().sqrt() + eps)).matrix();
    b -= (o.learning_rate * (mb / c1).array() / ((vb / c2).array().sqrt() + eps)).matrix();
  }
  Matrix logits = (xte * w).rowwise() + b;
  int correct = 0;
  for (Eigen::Index i = 0; i < logits.rows(); ++i) {
    Eigen::Index arg;
    logits.row(i).maxCoeff(&arg);
    correct += arg == yte[size_t(i)] ? 1 : 0;
  }
  return double(correct) / double(yte.size());
}

double MajorityAccuracy(const ProbeSet& train, const ProbeSet& test,
                        const std::vector<int>& classes) {
  std::map<int, int> counts;
  for (int l : train.label)
    if (std::find(classes.begin(), classes.end(), l) != classes.end()) ++counts[l];
  if (counts.empty()) return NAN;
  int best = counts.begin()->first;
  for (const auto& [l, c] : counts)
    if (c > counts[best]) best = l;
  int total = 0, correct = 0;
  for (int l : test.label) {
    if (std::find(classes.begin(), classes.end(), l) == classes.end()) continue;
    ++total;
    correct += l == best ? 1 : 0;
  }
  return total ? double(correct) / total : NAN;
}

namespace {

// Standardised targets of train and test with the training statistics.
void StandardTargets(const ProbeSet& train, const ProbeSet& test, Matrix* ytr, Matrix* yte) {
  *ytr = Targets(train);
  *yte = Targets(test);
  Eigen::RowVectorXd mean = ytr->colwise().mean();
  Eigen::RowVectorXd sd =
      ((ytr->rowwise() - mean).array().square().colwise().mean()).sqrt().max(1e-6).matrix();
  *ytr = ((ytr->rowwise() - mean).array().rowwise() / sd.array()).matrix();
  *yte = ((yte->rowwise() - mean).array().rowwise() / sd.array()).matrix();
}

}  // namespace

double RidgeRegressionMse(const ProbeSet& train, const ProbeSet& test, double ridge_lambda) {
  if (train.size() == 0 || test.size() == 0) return NAN;
  Matrix ytr, yte;
  StandardTargets(train, test, &ytr, &yte);
  Matrix xtr(static_cast<Eigen::Index>(train.size()), train.dim),
      xte(static_cast<Eigen::Index>(test.size()), test.dim);
  for (size_t i = 0; i < train.size(); ++i)
    for (int j = 0; j < train.dim; ++j) xtr(Eigen::Index(i), j) = train.x[i * train.dim + j];
  for (size_t i = 0; i < test.size(); ++i)
    for (int j = 0; j < test.dim; ++j) xte(Eigen::Index(i), j) = test.x[i * test.dim + j];
  Standardise(&xtr, &xte);
  // Targets and features are centred on train, so no bias column is needed.
  Matrix a = xtr.transpose() * xtr;
  a.diagonal().array() += ridge_lambda * double(xtr.rows());
  Matrix w = a.ldlt().solve(xtr.transpose() * ytr);
  return (xte * w - yte).array().square().mean();
}

std::vector<double> DefaultRidgeGrid() { return {1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3}; }

double SelectRidge(const ProbeSet& train, const std::vector<double>& grid, int folds) {
  WLA3_CHECK(!grid.empty() && folds >= 2) << "SelectRidge: a grid and two folds at least";
  WLA3_CHECK(train.group.size() == train.size()) << "SelectRidge: one group per row";
  const double largest = *std::max_element(grid.begin(), grid.end());
  std::vector<int> groups(train.group);
  std::sort(groups.begin(), groups.end());
  groups.erase(std::unique(groups.begin(), groups.end()), groups.end());
  if (groups.size() < 2) return largest;
  folds = std::min<int>(folds, static_cast<int>(groups.size()));
  // Fold of a row: the rank of its group modulo the fold count, so every fold has a group.
  auto fold_of = [&](int g) {
    return int(std::lower_bound(groups.begin(), groups.end(), g) - groups.begin()) % folds;
  };
  std::vector<double> loss(grid.size(), 0.0);
  for (int f = 0; f < folds; ++f) {
    ProbeSet fit, held;
    fit.dim = held.dim = train.dim;
    fit.target_dim = held.target_dim = train.target_dim;
    for (size_t i = 0; i < train.size(); ++i) {
      ProbeSet& dst = fold_of(train.group[i]) == f ? held : fit;
      dst.x.insert(dst.x.end(), train.x.begin() + i * train.dim,
                   train.x.begin() + (i + 1) * train.dim);
      dst.target.insert(dst.target.end(), train.target.begin() + i * train.target_dim,
                        train.target.begin() + (i + 1) * train.target_dim);
    }
    for (size_t k = 0; k < grid.size(); ++k) loss[k] += RidgeRegressionMse(fit, held, grid[k]);
  }
  size_t best = 0;
  for (size_t k = 1; k < grid.size(); ++k)
    if (loss[k] < loss[best] || (loss[k] == loss[best] && grid[k] > grid[best])) best = k;
  return grid[best];
}

double MeanPredictorMse(const ProbeSet& train, const ProbeSet& test) {
  if (train.size() == 0 || test.size() == 0) return NAN;
  Matrix ytr, yte;
  StandardTargets(train, test, &ytr, &yte);
  return yte.array().square().mean();
}

PcaMap FitPca(const std::vector<const ProbeSet*>& fit, int width) {
  WLA3_CHECK(!fit.empty() && width >= 1) << "FitPca: no sets or width " << width;
  const int dim = fit.front()->dim;
  WLA3_CHECK(dim > 0) << "FitPca: empty feature";
  Eigen::Index rows = 0;
  for (const ProbeSet* s : fit) {
    WLA3_CHECK_EQ(s->dim, dim);
    rows += static_cast<Eigen::Index>(s->x.size() / size_t(dim));
  }
  WLA3_CHECK(rows >= 2) << "FitPca: " << rows << " rows";
  Matrix x(rows, dim);
  Eigen::Index r = 0;
  for (const ProbeSet* s : fit)
    for (size_t i = 0; i < s->x.size() / size_t(dim); ++i, ++r)
      for (int j = 0; j < dim; ++j) x(r, j) = s->x[i * dim + j];
  Eigen::RowVectorXd mean = x.colwise().mean();
  Matrix centred = x.rowwise() - mean;
  Matrix cov = centred.transpose() * centred / double(rows - 1);
  Eigen::SelfAdjointEigenSolver<Matrix> eig(cov);  // eigenvalues ascending
  PcaMap m;
  m.dim = dim;
  m.width = std::min(width, dim);
  m.mean.assign(mean.data(), mean.data() + dim);
  m.basis.resize(size_t(dim) * m.width);
  for (int k = 0; k < m.width; ++k)
    for (int j = 0; j < dim; ++j)
      m.basis[size_t(j) * m.width + k] = eig.eigenvectors()(j, dim - 1 - k);
  return m;
}

ProbeSet Project(const ProbeSet& set, const PcaMap& map) {
  WLA3_CHECK_EQ(set.dim, map.dim);
  ProbeSet out = set;
  const size_t n = set.x.size() / size_t(set.dim);
  out.dim = map.width;
  out.x.assign(n * map.width, 0.0f);
  std::vector<double> row(map.width);
  for (size_t i = 0; i < n; ++i) {
    std::fill(row.begin(), row.end(), 0.0);
    for (int j = 0; j < map.dim; ++j) {
      const double v = set.x[i * map.dim + j] - map.mean[j];
      for (int k = 0; k < map.width; ++k) row[k] += v * map.basis[size_t(j) * map.width + k];
    }
    for (int k = 0; k < map.width; ++k) out.x[i * map.width + k] = static_cast<float>(row[k]);
  }
  return out;
}

namespace {

// The four splits a feature is evaluated on.
struct FeatureSets {
  ProbeSet human_train, human_test, robot_train, robot_test, control_train, control_test;
};

struct EpisodeFeatures {
  std::vector<float> values;  // transitions x dim
  int dim = 0;
};

// x_{t+1} - x_t of the first recorded camera, average-pooled to 8 x 8 x 3.
EpisodeFeatures PixelDifference(const WlamEpisode& ep, int image_size) {
  int slot = 0;
  while (slot < wlam::kNumCameraSlots && !ep.HasCamera(slot)) ++slot;
  WLA3_CHECK(slot < wlam::kNumCameraSlots) << ep.path << " has no camera";
  const int grid = 8, cell = image_size / grid;
  EpisodeFeatures f;
  f.dim = grid * grid * 3;
  f.values.assign(static_cast<size_t>(ep.steps - 1) * f.dim, 0.0f);
  const size_t frame = size_t(image_size) * image_size * 3;
  for (int t = 0; t + 1 < ep.steps; ++t) {
    const uint8_t* a = ep.images[slot].data() + t * frame;
    const uint8_t* b = a + frame;
    float* out = f.values.data() + size_t(t) * f.dim;
    for (int y = 0; y < grid * cell; ++y)
      for (int x = 0; x < grid * cell; ++x)
        for (int c = 0; c < 3; ++c) {
          const size_t p = (size_t(y) * image_size + x) * 3 + c;
          out[((y / cell) * grid + x / cell) * 3 + c] +=
              (float(b[p]) - float(a[p])) / (255.0f * cell * cell);
        }
  }
  return f;
}

void AddEpisode(const WlamEpisode& ep, int episode, const EpisodeFeatures& f, bool test,
                FeatureSets* sets) {
  const bool human = ep.attrs.family == "human";
  const int transitions = ep.steps - 1;
  for (int t = 0; t < transitions; ++t) {
    const float* row = f.values.data() + size_t(t) * f.dim;
    if (!ep.labels.empty()) {
      ProbeSet& s = human ? (test ? sets->human_test : sets->human_train)
                          : (test ? sets->robot_test : sets->robot_train);
      s.dim = f.dim;
      s.x.insert(s.x.end(), row, row + f.dim);
      s.label.push_back(ep.labels[t]);
      s.group.push_back(episode);
    }
    if (!ep.action_change.empty()) {
      ProbeSet& s = test ? sets->control_test : sets->control_train;
      s.dim = f.dim;
      s.target_dim = kProbeActionDim;
      s.x.insert(s.x.end(), row, row + f.dim);
      s.target.insert(s.target.end(), ep.action_change.begin() + size_t(t) * kProbeActionDim,
                      ep.action_change.begin() + size_t(t + 1) * kProbeActionDim);
      s.group.push_back(episode);
    }
  }
}

std::vector<int> Labels(const ProbeSet& s) {
  std::vector<int> l(s.label);
  std::sort(l.begin(), l.end());
  l.erase(std::unique(l.begin(), l.end()), l.end());
  return l;
}

std::vector<int> Shared(const std::vector<int>& a, const std::vector<int>& b) {
  std::vector<int> out;
  std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

// Every split of `s` on the top `width` principal directions of its training rows.
FeatureSets ProjectSets(const FeatureSets& s, int width) {
  std::vector<const ProbeSet*> fit;
  for (const ProbeSet* p : {&s.human_train, &s.robot_train})
    if (p->size() > 0) fit.push_back(p);
  const PcaMap m = FitPca(fit, width);
  auto project = [&](const ProbeSet& p) { return p.dim == 0 ? p : Project(p, m); };
  return {project(s.human_train), project(s.human_test),    project(s.robot_train),
          project(s.robot_test),  project(s.control_train), project(s.control_test)};
}

int FeatureDim(const FeatureSets& s) {
  for (const ProbeSet* p : {&s.human_train, &s.robot_train, &s.control_train})
    if (p->dim > 0) return p->dim;
  return 0;
}

struct Row {
  std::string name;
  double human = NAN, robot = NAN, control = NAN, human_to_robot = NAN, robot_to_human = NAN;
  // Within each composite on the classes both training splits contain: the
  // cross-embodiment table's within-domain cells, read on the classes its transfer cells
  // are read on.
  double human_shared = NAN, robot_shared = NAN;
  double ridge = NAN;  // the penalty the control regression used
};

// How the control regression's penalty is set: chosen by validation, or fixed.
struct RidgeChoice {
  bool select = true;
  double fixed = 1e-3;
  int folds = 3;
};

Row Evaluate(const std::string& name, const FeatureSets& s, const LinearProbeOptions& lo,
             const RidgeChoice& ridge) {
  Row r;
  r.name = name;
  r.ridge = ridge.select && s.control_train.size() > 0
                ? SelectRidge(s.control_train, DefaultRidgeGrid(), ridge.folds)
                : ridge.fixed;
  const std::vector<int> human_labels = Labels(s.human_train), robot_labels = Labels(s.robot_train);
  r.human = LinearProbeAccuracy(s.human_train, s.human_test, human_labels, lo);
  r.robot = LinearProbeAccuracy(s.robot_train, s.robot_test, robot_labels, lo);
  r.control = RidgeRegressionMse(s.control_train, s.control_test, r.ridge);
  const std::vector<int> shared = Shared(human_labels, robot_labels);
  r.human_to_robot = LinearProbeAccuracy(s.human_train, s.robot_test, shared, lo);
  r.robot_to_human = LinearProbeAccuracy(s.robot_train, s.human_test, shared, lo);
  // On the shared classes; the same classifier as above when the composite has no other.
  r.human_shared = shared == human_labels
                       ? r.human
                       : LinearProbeAccuracy(s.human_train, s.human_test, shared, lo);
  r.robot_shared = shared == robot_labels
                       ? r.robot
                       : LinearProbeAccuracy(s.robot_train, s.robot_test, shared, lo);
  return r;
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

nlohmann::json JsonValue(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

// The rows as a markdown table (appended to `md`) and as JSON objects.
nlohmann::json RenderTable(const std::vector<Row>& rows, std::ostringstream* md) {
  *md << "| feature | human top-1 % | robot top-1 % | avg % | control MSE | human->robot % | "
         "robot->human % |\n"
      << "| --- | --- | --- | --- | --- | --- | --- |\n";
  nlohmann::json table = nlohmann::json::array();
  for (const Row& r : rows) {
    const double avg = (r.human + r.robot) / 2;
    *md << "| " << r.name << " | " << Fixed(100 * r.human, 2) << " | " << Fixed(100 * r.robot, 2)
        << " | " << Fixed(100 * avg, 2) << " | " << Fixed(r.control, 3) << " | "
        << Fixed(100 * r.human_to_robot, 2) << " | " << Fixed(100 * r.robot_to_human, 2) << " |\n";
    table.push_back({{"feature", r.name},
                     {"human_top1", JsonValue(r.human)},
                     {"robot_top1", JsonValue(r.robot)},
                     {"avg_top1", JsonValue(avg)},
                     {"control_mse", JsonValue(r.control)},
                     {"control_ridge", JsonValue(r.ridge)},
                     {"human_to_robot_top1", JsonValue(r.human_to_robot)},
                     {"robot_to_human_top1", JsonValue(r.robot_to_human)}});
  }
  return table;
}

// The paper's cross-embodiment table: within-domain (H->H, R->R) and transfer (H->R,
// R->H) top-1 on the same shared classes, so the four cells differ only in which
// composite trains and which tests.
nlohmann::json RenderTransferTable(const std::vector<Row>& rows, std::ostringstream* md) {
  *md << "| feature | H->H % | R->R % | within avg % | H->R % | R->H % | cross avg % |\n"
      << "| --- | --- | --- | --- | --- | --- | --- |\n";
  nlohmann::json table = nlohmann::json::array();
  for (const Row& r : rows) {
    const double within = (r.human_shared + r.robot_shared) / 2;
    const double cross = (r.human_to_robot + r.robot_to_human) / 2;
    *md << "| " << r.name << " | " << Fixed(100 * r.human_shared, 2) << " | "
        << Fixed(100 * r.robot_shared, 2) << " | " << Fixed(100 * within, 2) << " | "
        << Fixed(100 * r.human_to_robot, 2) << " | " << Fixed(100 * r.robot_to_human, 2) << " | "
        << Fixed(100 * cross, 2) << " |\n";
    table.push_back({{"feature", r.name},
                     {"human_to_human_top1", JsonValue(r.human_shared)},
                     {"robot_to_robot_top1", JsonValue(r.robot_shared)},
                     {"within_avg_top1", JsonValue(within)},
                     {"human_to_robot_top1", JsonValue(r.human_to_robot)},
                     {"robot_to_human_top1", JsonValue(r.robot_to_human)},
                     {"cross_avg_top1", JsonValue(cross)}});
  }
  return table;
}

// The table's accuracies as grouped bars, one group per feature.
BarChart ProbeChart(const std::vector<Row>& rows) {
  BarChart c;
  c.title = "Latent-action probes: top-1 accuracy of a linear probe per feature";
  c.ylabel = "top-1 accuracy (%)";
  c.series = {"human", "robot", "human->robot", "robot->human"};
  for (const Row& r : rows) {
    c.groups.push_back(r.name.substr(0, r.name.find(" (")));
    c.values.push_back(
        {100 * r.human, 100 * r.robot, 100 * r.human_to_robot, 100 * r.robot_to_human});
  }
  return c;
}

class ProbeStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    const std::string dir = ctx.attempt.artifact_dir;
    const std::string ckpt = ResolvePath(dir, so.GetString("checkpoint"));
    const std::string annotations = ResolvePath(dir, so.GetString("annotations"));
    const std::string data_dir = ResolvePath(dir, so.GetString("data"));
    const int mod = static_cast<int>(so.GetInt("test_seed_mod"));
    const bool validation = so.GetString("split") == "validation";
    // The episodes scored: the test split, or the validation split (the test unread).
    const ProbeSplit scored = validation ? ProbeSplit::kValidation : ProbeSplit::kTest;
    Expected<LoadedWlam> trained = LoadWlam(ckpt);
    if (!trained.ok()) return trained.status().WithContext("probe: WLAM checkpoint");
    const wlam::WlamOptions& mo = trained->model->options();
    // The random-init baseline: same architecture and input statistics, untrained.
    nn::ParameterArena random_arena(static_cast<uint64_t>(so.GetInt("random_seed")));
    wlam::WlamModel random_model(random_arena, mo);
    random_model.SetStateStatistics(trained->model->state_mean(), trained->model->state_std());
    for (int h = 1; h <= mo.max_offset; ++h)
      random_model.SetStateChangeStatistics(h, trained->model->state_change_std(h));
    WlamDatasetOptions dso;
    dso.max_episodes = static_cast<int>(so.GetInt("max_episodes"));
    // Whole recordings only: partial ones hold the reach and grasp alone and would tilt
    // the label and transfer splits toward them, so a recording with partial episodes
    // is probed on the same episodes as one without.
    dso.whole_only = true;
    Expected<WlamDataset> data = WlamDataset::Load(data_dir, dso);
    if (!data.ok()) return data.status().WithContext("probe data");
    enum { kPixel, kRandomG, kRandomZ, kG, kZ, kNumFeatures };
    const char* names[kNumFeatures] = {"pixel difference", "random-init WLAM g",
                                       "random-init WLAM z_bar", "WLAM g", "WLAM z_bar"};
    std::array<FeatureSets, kNumFeatures> sets;
    int train_episodes = 0, test_episodes = 0;
    for (size_t e = 0; e < data->episodes().size(); ++e) {
      const WlamEpisode& ep = data->episodes()[e];
      const int episode = static_cast<int>(e);
      if (ctx.cancel->cancelled()) return Status::Cancelled("probe cancelled");
      if (ep.steps < 2) continue;
      const ProbeUse use = ProbeUseOf(ep.attrs.seed, mod, scored);
      if (use == ProbeUse::kSkip) continue;
      const bool test = use == ProbeUse::kScore;
      (test ? test_episodes : train_episodes) += 1;
      const std::string file =
          annotations + "/" + std::filesystem::path(ep.path).stem().string() + ".wlam";
      Expected<EpisodeAnnotation> a = ReadAnnotation(file);
      if (!a.ok()) return a.status().WithContext("probe (run the annotate stage first)");
      if (a->transitions != ep.steps - 1)
        return Status::FailedPrecondition("probe: " + file + " does not match " + ep.path);
      EpisodeAnnotation r = AnnotateEpisode(random_model, *data, ep, a->segment);
      AddEpisode(ep, episode, PixelDifference(ep, data->image_size()), test, &sets[kPixel]);
      AddEpisode(ep, episode, {r.g, r.feature_dim}, test, &sets[kRandomG]);
      AddEpisode(ep, episode, {r.z_bar, r.latent_dim}, test, &sets[kRandomZ]);
      AddEpisode(ep, episode, {a->g, a->feature_dim}, test, &sets[kG]);
      AddEpisode(ep, episode, {a->z_bar, a->latent_dim}, test, &sets[kZ]);
    }
    if (train_episodes == 0 || test_episodes == 0)
      return Status::FailedPrecondition(
          std::string("probe: need training and ") + (validation ? "validation" : "test") +
          " episodes (test: seed % " + std::to_string(mod) + " == " + std::to_string(mod - 1) +
          ", validation: seed % " + std::to_string(mod) + " == " + std::to_string(mod - 2) +
          "); found " + std::to_string(train_episodes) + " and " + std::to_string(test_episodes));
    LinearProbeOptions lo;
    lo.iterations = static_cast<int>(so.GetInt("iterations"));
    lo.learning_rate = static_cast<float>(so.GetFloat("probe_learning_rate"));
    RidgeChoice ridge;
    ridge.select = so.GetBool("ridge_select");
    ridge.fixed = so.GetFloat("ridge");
    std::vector<Row> rows;
    {
      const FeatureSets& s = sets[kPixel];
      Row chance;
      chance.name = "chance (majority class / mean)";
      chance.human = MajorityAccuracy(s.human_train, s.human_test, Labels(s.human_train));
      chance.robot = MajorityAccuracy(s.robot_train, s.robot_test, Labels(s.robot_train));
      chance.control = MeanPredictorMse(s.control_train, s.control_test);
      const std::vector<int> shared = Shared(Labels(s.human_train), Labels(s.robot_train));
      chance.human_to_robot = MajorityAccuracy(s.human_train, s.robot_test, shared);
      chance.robot_to_human = MajorityAccuracy(s.robot_train, s.human_test, shared);
      chance.human_shared = MajorityAccuracy(s.human_train, s.human_test, shared);
      chance.robot_shared = MajorityAccuracy(s.robot_train, s.robot_test, shared);
      rows.push_back(chance);
    }
    const int width = static_cast<int>(so.GetInt("matched_width"));
    const int total = width > 0 ? 2 * kNumFeatures : kNumFeatures;
    for (int f = 0; f < kNumFeatures; ++f) {
      rows.push_back(Evaluate(names[f], sets[f], lo, ridge));
      ctx.reporter->Progress(f + 1, total, {});
    }
    std::ostringstream md;
    nlohmann::json table = RenderTable(rows, &md);
    nlohmann::json matched_table;
    std::vector<Row> transfer_rows = rows;
    if (width > 0) {
      // Features no wider than `width` are already at it: their rows are the same.
      std::vector<Row> matched = {rows[0]};
      for (int f = 0; f < kNumFeatures; ++f) {
        if (ctx.cancel->cancelled()) return Status::Cancelled("probe cancelled");
        const int dim = FeatureDim(sets[f]);
        if (dim > width)
          matched.push_back(Evaluate(std::string(names[f]) + " (" + std::to_string(dim) + " -> " +
                                         std::to_string(width) + " PCA)",
                                     ProjectSets(sets[f], width), lo, ridge));
        else
          matched.push_back(rows[size_t(f) + 1]);
        ctx.reporter->Progress(kNumFeatures + f + 1, total, {});
      }
      md << "\nEvery feature at " << width
         << " dims (its top principal directions on the training rows):\n\n";
      matched_table = RenderTable(matched, &md);
      transfer_rows = matched;
    }
    // The paper maps every method through one frozen adapter to the same width before
    // its reader; here that is the matched width's projection (the native widths when
    // matched_width is 0).
    const std::vector<int> shared_classes =
        Shared(Labels(sets[kPixel].human_train), Labels(sets[kPixel].robot_train));
    md << "\nCross-embodiment transfer on the " << shared_classes.size()
       << " classes both training splits contain"
       << (width > 0 ? ", every feature at " + std::to_string(width) + " dims" : std::string())
       << " (H: human composite, R: robot composite; X->Y: trained on X's training "
          "episodes, tested on Y's test episodes):\n\n";
    nlohmann::json transfer_table = RenderTransferTable(transfer_rows, &md);
    const FeatureSets& s0 = sets[kPixel];
    nlohmann::json result = {{"rank", ctx.attempt.rank},
                             {"model_config", mo.ConfigString()},
                             {"split", validation ? "validation" : "test"},
                             {"train_episodes", train_episodes},
                             {"test_episodes", test_episodes},
                             {"frames",
                              {{"human_train", s0.human_train.size()},
                               {"human_test", s0.human_test.size()},
                               {"robot_train", s0.robot_train.size()},
                               {"robot_test", s0.robot_test.size()},
                               {"control_train", s0.control_train.size()},
                               {"control_test", s0.control_test.size()}}},
                             {"table", table},
                             {"matched_width", width},
                             {"table_matched", matched_table},
                             {"shared_classes", shared_classes},
                             {"table_transfer", transfer_table}};
    if (ctx.attempt.rank == 0) {
      std::error_code ec;
      std::filesystem::create_directories(dir, ec);
      WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/probe.md", md.str()));
      WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/probe.json", result.dump(1)));
      // The chart is a picture of probe.json: without it the table still stands.
      if (Status chart = WriteBarChart(ProbeChart(rows), dir + "/probe.png"); !chart.ok())
        ctx.reporter->Log("probe: probe.png not drawn: " + chart.message());
    }
    ctx.reporter->Log("probe:\n" + md.str());
    return result.dump();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeProbeStage() { return std::make_unique<ProbeStage>(); }

}  // namespace wla3::stages
