// Whole models against PyTorch: a small pre-norm transformer and a small Perceiver,
// loss and every gradient within 1e-4 relative of the float64 reference written by
// tests/reference/make_reference.py (committed data; see that script to regenerate).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "wla3/nn/attention.h"

namespace wla3::nn {
namespace {

struct RefTensor {
  std::vector<int64_t> dims;
  std::vector<double> values;
};
using RefFile = std::map<std::string, RefTensor>;

RefFile Load(const std::string& name) {
  const char* repo = std::getenv("WLA3_REPO_DIR");
  const std::string path = std::string(repo ? repo : ".") + "/tests/reference/" + name;
  std::ifstream in(path);
  RefFile file;
  EXPECT_TRUE(in.good()) << "cannot read " << path << " (is WLA3_REPO_DIR set?)";
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream head(line);
    std::string word, tname;
    int rank = 0;
    head >> word >> tname >> rank;
    EXPECT_EQ(word, "tensor") << line;
    RefTensor t;
    int64_t n = 1;
    for (int i = 0; i < rank; ++i) {
      int64_t d;
      head >> d;
      t.dims.push_back(d);
      n *= d;
    }
    std::getline(in, line);
    std::istringstream body(line);
    t.values.resize(size_t(n));
    for (double& v : t.values) body >> v;
    EXPECT_FALSE(body.fail()) << tname;
    file[tname] = std::move(t);
  }
  return file;
}

Tensor ToTensor(const RefTensor& r, bool requires_grad = false) {
  std::vector<float> v(r.values.begin(), r.values.end());
  return Tensor::FromVector(Shape(r.dims.data(), int(r.dims.size())), v, requires_grad);
}

// Relative error of a whole tensor (L2), and the worst element relative to the
// tensor's largest magnitude.
void ExpectClose(const float* got, const RefTensor& want, const std::string& what,
                 double tol = 1e-4) {
  double diff2 = 0, ref2 = 0, max_ref = 0, max_diff = 0;
  for (size_t i = 0; i < want.values.size(); ++i) {
    const double d = double(got[i]) - want.values[i];
    diff2 += d * d;
    ref2 += want.values[i] * want.values[i];
    max_ref = std::max(max_ref, std::fabs(want.values[i]));
    max_diff = std::max(max_diff, std::fabs(d));
  }
  const double rel = std::sqrt(diff2) / std::max(std::sqrt(ref2), 1e-30);
  EXPECT_LE(rel, tol) << what << ": L2 relative error " << rel;
  EXPECT_LE(max_diff, tol * std::max(max_ref, 1e-30))
      << what << ": worst element error " << max_diff << " (max |ref| " << max_ref << ")";
}

// Copies every parameter from the reference and checks the name sets are equal.
void LoadParameters(const RefFile& ref, ParameterArena& arena) {
  int in_file = 0;
  for (const auto& [name, t] : ref) {
    if (name.rfind("grad:", 0) == 0 || name.rfind("input:", 0) == 0 || name == "loss") continue;
    ++in_file;
    const ParamId id = arena.Find(name);
    ASSERT_GE(id, 0) << "reference parameter " << name << " not in the model";
    const ParamInfo& p = arena.info(id);
    ASSERT_EQ(p.shape, Shape(t.dims.data(), int(t.dims.size()))) << name;
    for (size_t i = 0; i < p.size; ++i) arena.data()[p.offset + i] = float(t.values[i]);
  }
  EXPECT_EQ(size_t(in_file), arena.params().size());
}

void ExpectGradients(const RefFile& ref, const ParameterArena& arena) {
  for (const ParamInfo& p : arena.params()) {
    ExpectClose(arena.grads() + p.offset, ref.at("grad:" + p.name), "grad of " + p.name);
  }
}

TEST(ReferenceModel, SmallTransformerMatchesPyTorch) {
  const RefFile ref = Load("transformer.txt");
  ASSERT_FALSE(ref.empty());
  ParameterArena arena;
  std::vector<TransformerBlock> blocks;
  for (int i = 0; i < 2; ++i) {
    blocks.emplace_back(arena, "blocks." + std::to_string(i),
                        TransformerBlockOptions{16, 4, 4, Activation::kGelu, 1e-5f});
  }
  LayerNorm ln_f(arena, "ln_f", 16);
  Linear head(arena, "head", 16, 3);
  LoadParameters(ref, arena);
  Tensor x = ToTensor(ref.at("input:x"), true);
  Tensor target = ToTensor(ref.at("input:target"));
  Tensor keep = ToTensor(ref.at("input:keep"));
  arena.ZeroGrad();
  tensor::Tape tape;
  Tensor h = x;
  for (const auto& b : blocks) h = b.Forward(h, {keep, false});
  Tensor loss = tensor::MseLoss(head.Forward(ln_f.Forward(h)), target);
  tape.Backward(loss);
  ExpectClose(loss.data(), ref.at("loss"), "loss");
  ExpectClose(x.grad(), ref.at("grad:input:x"), "grad of input");
  ExpectGradients(ref, arena);
}

TEST(ReferenceModel, SmallPerceiverMatchesPyTorch) {
  const RefFile ref = Load("perceiver.txt");
  ASSERT_FALSE(ref.empty());
  ParameterArena arena;
  PerceiverBlock block(arena, "p", {16, 12, 2, 2, 1, 4, 1e-5f});
  Linear head(arena, "head", 16, 2);
  LoadParameters(ref, arena);
  Tensor context = ToTensor(ref.at("input:context"), true);
  Tensor target = ToTensor(ref.at("input:target"));
  Tensor keep = ToTensor(ref.at("input:keep"));
  Tensor mask = ToTensor(ref.at("input:mask"));
  arena.ZeroGrad();
  tensor::Tape tape;
  Tensor y = head.Forward(block.Forward(block.InitialLatents(2), context, {keep, false}));
  Tensor loss = tensor::MaskedMse(y, target, mask);
  tape.Backward(loss);
  ExpectClose(loss.data(), ref.at("loss"), "loss");
  ExpectClose(context.grad(), ref.at("grad:input:context"), "grad of context");
  ExpectGradients(ref, arena);
}

}  // namespace
}  // namespace wla3::nn
