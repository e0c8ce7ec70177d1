#include "dlvins/loop/vlad/vlad.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <Eigen/Core>

#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/tensor_file.h"

namespace dlvins::loop {
namespace {

namespace fs = std::filesystem;
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

static_assert(std::endian::native == std::endian::little, "VLAD files store little-endian float32");

constexpr const char* kMagic = "dlvins-vlad-centres 1";
/// F.normalize's eps (AnyLoc normalizes with it everywhere).
constexpr double kNormEps = 1e-12;

double norm(const float* v, std::size_t n) {
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) s += static_cast<double>(v[i]) * v[i];
  return std::sqrt(s);
}

/// v / max(||v||, eps), in place.
void normalize(float* v, std::size_t n) {
  const auto inv = static_cast<float>(1.0 / std::max(norm(v, n), kNormEps));
  for (std::size_t i = 0; i < n; ++i) v[i] *= inv;
}

std::vector<float> unitRows(const std::vector<float>& rows, std::size_t dim) {
  std::vector<float> out = rows;
  for (std::size_t r = 0; r < out.size() / dim; ++r) normalize(out.data() + r * dim, dim);
  return out;
}

/// Integer dot product of two int8 vectors; compiled for several instruction sets, picked at load.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) std::int32_t dotInt8(const std::int8_t* a,
                                                                                                   const std::int8_t* b,
                                                                                                   std::size_t n) {
  std::int32_t s = 0;
  for (std::size_t i = 0; i < n; ++i) s += static_cast<std::int16_t>(a[i]) * static_cast<std::int16_t>(b[i]);
  return s;
}

struct Quantized {
  float scale = 0.0f;  // x ~ scale * code
  float error = 0.0f;  // ||x - scale * code||
};

/// Symmetric int8 quantization of `x` [n] with one scale (max |x| -> 127).
Quantized quantize(const float* x, std::size_t n, std::int8_t* code) {
  float peak = 0.0f;
  for (std::size_t i = 0; i < n; ++i) peak = std::max(peak, std::abs(x[i]));
  Quantized q;
  if (peak == 0.0f) {
    std::fill(code, code + n, std::int8_t{0});
    return q;
  }
  q.scale = peak / 127.0f;
  double e = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const float c = std::clamp(std::nearbyint(x[i] / q.scale), -127.0f, 127.0f);
    code[i] = static_cast<std::int8_t>(c);
    const double r = static_cast<double>(x[i]) - static_cast<double>(q.scale) * c;
    e += r * r;
  }
  q.error = static_cast<float>(std::sqrt(e));
  return q;
}

InputError fileError(const fs::path& file, const std::string& field, const std::string& what) {
  return InputError(what, {file.string(), 0, field});
}

}  // namespace

VladVocabulary::VladVocabulary(std::vector<float> centres, int k, int dim, std::string features)
    : k_(k), dim_(dim), centres_(std::move(centres)), features_(std::move(features)) {
  if (k < 1 || dim < 1 || centres_.size() != static_cast<std::size_t>(k) * static_cast<std::size_t>(dim))
    throw InputError(fmt::format("{} values are not {} centres of {} dimensions", centres_.size(), k, dim),
                     {"", 0, "centres"});
  for (float v : centres_)
    if (!std::isfinite(v)) throw InputError("a VLAD centre is not finite", {"", 0, "centres"});
  unit_ = unitRows(centres_, static_cast<std::size_t>(dim));
}

VladVocabulary VladVocabulary::fit(const std::vector<float>& features, int dim, int k, int iterations,
                                   std::uint64_t seed) {
  if (dim < 1 || features.size() % static_cast<std::size_t>(dim) != 0)
    throw InputError(fmt::format("{} values are not rows of {} dimensions", features.size(), dim), {"", 0, "dim"});
  const auto n = static_cast<Eigen::Index>(features.size() / static_cast<std::size_t>(dim));
  if (k < 1 || n < k)
    throw InputError(fmt::format("{} centres asked of {} features (need at least one each)", k, n), {"", 0, "k"});
  const auto d = static_cast<std::size_t>(dim);
  const std::vector<float> unit = unitRows(features, d);
  const Eigen::Map<const RowMatrix> X(unit.data(), n, dim);

  // k-means++ on the cosine distance 1 - cos (for unit vectors half the squared distance).
  std::mt19937_64 rng(seed);
  const auto uniform = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  RowMatrix C(k, dim);
  Eigen::VectorXd far(n);
  auto first = static_cast<Eigen::Index>(rng() % static_cast<std::uint64_t>(n));
  C.row(0) = X.row(first);
  far = (1.0 - (X * C.row(0).transpose()).cast<double>().array()).max(0.0).matrix();
  for (int c = 1; c < k; ++c) {
    const double total = far.sum();
    Eigen::Index pick = 0;
    if (total > 0.0) {
      double r = uniform() * total;
      pick = n - 1;
      for (Eigen::Index i = 0; i < n; ++i) {
        r -= far[i];
        if (r < 0.0 && far[i] > 0.0) {
          pick = i;
          break;
        }
      }
    } else {
      pick = static_cast<Eigen::Index>(rng() % static_cast<std::uint64_t>(n));  // all features coincide
    }
    C.row(c) = X.row(pick);
    far = far.cwiseMin((1.0 - (X * C.row(c).transpose()).cast<double>().array()).max(0.0).matrix());
  }

  // Lloyd rounds: assignment by cosine to the unit centres, centres = means of their members.
  std::vector<int> label(static_cast<std::size_t>(n), -1);
  std::vector<float> best(static_cast<std::size_t>(n));
  RowMatrix U = C;
  RowMatrix S;
  for (int it = 0; it < std::max(iterations, 1); ++it) {
    for (int c = 0; c < k; ++c) {
      const float l = U.row(c).norm();
      if (l > 0.0f) U.row(c) /= l;
    }
    S.noalias() = X * U.transpose();
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index arg = 0;
      best[static_cast<std::size_t>(i)] = S.row(i).maxCoeff(&arg);
      changed |= label[static_cast<std::size_t>(i)] != static_cast<int>(arg);
      label[static_cast<std::size_t>(i)] = static_cast<int>(arg);
    }
    if (!changed && it > 0) break;
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(k, dim);
    std::vector<Eigen::Index> count(static_cast<std::size_t>(k), 0);
    for (Eigen::Index i = 0; i < n; ++i) {
      const int c = label[static_cast<std::size_t>(i)];
      sum.row(c) += X.row(i).cast<double>();
      ++count[static_cast<std::size_t>(c)];
    }
    for (int c = 0; c < k; ++c) {
      if (count[static_cast<std::size_t>(c)] > 0) {
        C.row(c) = (sum.row(c) / static_cast<double>(count[static_cast<std::size_t>(c)])).cast<float>();
      } else {  // empty: the feature farthest from its centre starts it again
        const auto worst = std::min_element(best.begin(), best.end()) - best.begin();
        C.row(c) = X.row(worst);
        best[static_cast<std::size_t>(worst)] = std::numeric_limits<float>::infinity();
      }
    }
    U = C;
  }
  return VladVocabulary(std::vector<float>(C.data(), C.data() + C.size()), k, dim);
}

void VladVocabulary::save(const fs::path& file) const {
  std::string features = features_;  // one header line
  std::replace(features.begin(), features.end(), '\n', ' ');
  std::string out = fmt::format("{}\nk {}\ndim {}\nfeatures {}\ndata\n", kMagic, k_, dim_, features);
  const std::size_t header = out.size();
  out.resize(header + centres_.size() * sizeof(float));
  std::memcpy(out.data() + header, centres_.data(), centres_.size() * sizeof(float));
  writeFileAtomically(file, out);
}

VladVocabulary VladVocabulary::load(const fs::path& file, int expected_dim) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw fileError(file, "vocabulary", "VLAD vocabulary file not found");
  std::ifstream in(file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) throw fileError(file, "vocabulary", "cannot read the VLAD vocabulary");
  VladVocabulary v;
  if (bytes.rfind("PK\x03\x04", 0) == 0) {  // a zip: torch.save of the centres (AnyLoc's c_centers.pt)
    const dnn::TensorFile t = dnn::loadTensorFile(file);
    if (t.shape.size() != 2 || t.shape[0] < 1 || t.shape[1] < 1)
      throw fileError(file, "centres", fmt::format("tensor of {} dimensions, expected [k, dim]", t.shape.size()));
    try {
      v = VladVocabulary(t.values, static_cast<int>(t.shape[0]), static_cast<int>(t.shape[1]));
    } catch (const InputError& e) {
      throw fileError(file, "centres", e.detail());
    }
  } else if (bytes.rfind(std::string(kMagic) + "\n", 0) == 0) {
    const auto end = bytes.find("\ndata\n");
    if (end == std::string::npos) throw fileError(file, "data", "VLAD vocabulary header has no data line");
    std::istringstream header(bytes.substr(0, end));
    std::string line;
    std::getline(header, line);  // magic
    int k = 0, dim = 0;
    std::string features;
    int line_no = 1;
    while (std::getline(header, line)) {
      ++line_no;
      const auto space = line.find(' ');
      const std::string key = line.substr(0, space), value = space == std::string::npos ? "" : line.substr(space + 1);
      try {
        if (key == "k")
          k = std::stoi(value);
        else if (key == "dim")
          dim = std::stoi(value);
        else if (key == "features")
          features = value;
        else
          throw InputError("unknown header field", {file.string(), line_no, key});
      } catch (const std::logic_error&) {
        throw InputError(fmt::format("'{}' is not a number", value), {file.string(), line_no, key});
      }
    }
    if (k < 1 || dim < 1) throw fileError(file, "k", fmt::format("header gives k {} and dim {}", k, dim));
    const std::size_t data = end + 6, want = static_cast<std::size_t>(k) * static_cast<std::size_t>(dim);
    if (bytes.size() - data != want * sizeof(float))
      throw fileError(file, "data",
                      fmt::format("{} data bytes, expected {} ({} x {} float32): truncated or corrupt",
                                  bytes.size() - data, want * sizeof(float), k, dim));
    std::vector<float> centres(want);
    std::memcpy(centres.data(), bytes.data() + data, want * sizeof(float));
    try {
      v = VladVocabulary(std::move(centres), k, dim, features);
    } catch (const InputError& e) {
      throw fileError(file, "data", e.detail());
    }
  } else {
    throw fileError(file, "vocabulary",
                    "neither a dlvins VLAD vocabulary nor a PyTorch tensor file (AnyLoc's c_centers.pt)");
  }
  if (expected_dim > 0 && v.dim() != expected_dim)
    throw fileError(file, "dim",
                    fmt::format("VLAD centres are {}-d, the features are {}-d (a vocabulary of another network "
                                "or layer?)",
                                v.dim(), expected_dim));
  return v;
}

int VladVocabulary::assign(const float* feature) const {
  int arg = 0;
  double best = -std::numeric_limits<double>::infinity();
  const auto d = static_cast<std::size_t>(dim_);
  for (int c = 0; c < k_; ++c) {
    const float* u = unit_.data() + static_cast<std::size_t>(c) * d;
    double s = 0.0;
    for (std::size_t i = 0; i < d; ++i) s += static_cast<double>(feature[i]) * u[i];
    if (s > best) {
      best = s;
      arg = c;
    }
  }
  return arg;
}

std::vector<float> VladVocabulary::aggregate(const float* features, std::size_t n) const {
  std::vector<float> out;
  aggregate(features, n, out);
  return out;
}

void VladVocabulary::aggregate(const float* features, std::size_t n, std::vector<float>& out) const {
  const auto d = static_cast<std::size_t>(dim_);
  out.assign(descriptorSize(), 0.0f);
  if (n == 0) return;
  // Labels: argmax over centres of x . u_c (the feature's own norm does not change the argmax).
  const Eigen::Map<const RowMatrix> X(features, static_cast<Eigen::Index>(n), dim_);
  const Eigen::Map<const RowMatrix> U(unit_.data(), k_, dim_);
  const RowMatrix S = X * U.transpose();
  std::vector<char> used(static_cast<std::size_t>(k_), 0);
  std::vector<float> x(d);
  for (std::size_t r = 0; r < n; ++r) {
    Eigen::Index c = 0;
    S.row(static_cast<Eigen::Index>(r)).maxCoeff(&c);
    std::memcpy(x.data(), features + r * d, d * sizeof(float));
    normalize(x.data(), d);
    float* block = out.data() + static_cast<std::size_t>(c) * d;
    const float* centre = centres_.data() + static_cast<std::size_t>(c) * d;
    for (std::size_t i = 0; i < d; ++i) block[i] += x[i] - centre[i];
    used[static_cast<std::size_t>(c)] = 1;
  }
  for (int c = 0; c < k_; ++c)
    if (used[static_cast<std::size_t>(c)]) normalize(out.data() + static_cast<std::size_t>(c) * d, d);
  normalize(out.data(), out.size());
}

VladDatabase::VladDatabase(std::size_t dim) : dim_(dim) {
  if (dim == 0) throw InputError("a VLAD database needs descriptors of at least one dimension", {"", 0, "dim"});
}

void VladDatabase::add(std::uint64_t entry, const std::vector<float>& descriptor) {
  if (descriptor.size() != dim_)
    throw InputError(fmt::format("descriptor of size {}, the database holds {}", descriptor.size(), dim_),
                     {"", 0, "descriptor"});
  for (float v : descriptor)
    if (!std::isfinite(v)) throw InputError("descriptor is not finite", {"", 0, "descriptor"});
  const std::size_t at = exact_.size();
  exact_.insert(exact_.end(), descriptor.begin(), descriptor.end());
  float* x = exact_.data() + at;
  if (norm(x, dim_) > 0.0) normalize(x, dim_);
  codes_.resize(codes_.size() + dim_);
  const Quantized q = quantize(x, dim_, codes_.data() + at);
  ids_.push_back(entry);
  scales_.push_back(q.scale);
  errors_.push_back(q.error);
}

std::vector<VladDatabase::Result> VladDatabase::query(const std::vector<float>& descriptor, std::size_t max_results,
                                                      std::uint64_t before, double tau_sim) const {
  if (descriptor.size() != dim_)
    throw InputError(fmt::format("query descriptor of size {}, the database holds {}", descriptor.size(), dim_),
                     {"", 0, "descriptor"});
  std::vector<float> q = descriptor;
  if (norm(q.data(), dim_) > 0.0) normalize(q.data(), dim_);
  std::vector<std::int8_t> qc(dim_);
  const Quantized qq = quantize(q.data(), dim_, qc.data());
  double qc_norm = 0.0;
  for (const std::int8_t c : qc) qc_norm += static_cast<double>(c) * c;
  const double q_hat_norm = qq.scale * std::sqrt(qc_norm);

  // Scan: s_approx = q^ . x^ from the int8 codes. With q = q^ + e_q and x = x^ + e_x,
  // |q.x - q^.x^| = |e_q.x + q^.e_x| <= ||e_q|| ||x|| + ||q^|| ||e_x||: every entry whose upper
  // bound reaches tau_sim (and the k-th best lower bound) is re-ranked in float.
  constexpr double kSlack = 1e-5;  // the float re-rank's own rounding
  struct Candidate {
    double lower, upper;
    std::size_t index;
  };
  std::vector<Candidate> cand;
  for (std::size_t i = 0; i < ids_.size(); ++i) {
    if (ids_[i] >= before) continue;
    const double a = static_cast<double>(qq.scale) * scales_[i] * dotInt8(qc.data(), codes_.data() + i * dim_, dim_);
    const double bound = qq.error * (scales_[i] > 0.0f ? 1.0 : 0.0) + q_hat_norm * errors_[i] + kSlack;
    if (a + bound >= tau_sim) cand.push_back({a - bound, a + bound, i});
  }
  if (max_results > 0 && cand.size() > max_results) {
    std::vector<double> lowers(cand.size());
    for (std::size_t c = 0; c < cand.size(); ++c) lowers[c] = cand[c].lower;
    std::nth_element(lowers.begin(), lowers.begin() + static_cast<std::ptrdiff_t>(max_results - 1), lowers.end(),
                     std::greater<>());
    const double kth = lowers[max_results - 1];
    cand.erase(std::remove_if(cand.begin(), cand.end(), [&](const Candidate& c) { return c.upper < kth; }), cand.end());
  }
  last_reranked_ = cand.size();
  std::vector<Result> out;
  for (const Candidate& c : cand) {
    const float* x = exact_.data() + c.index * dim_;
    double s = 0.0;
    for (std::size_t j = 0; j < dim_; ++j) s += static_cast<double>(q[j]) * x[j];
    if (s >= tau_sim) out.push_back({ids_[c.index], s});
  }
  std::sort(out.begin(), out.end(), [](const Result& a, const Result& b) {
    return a.similarity != b.similarity ? a.similarity > b.similarity : a.entry < b.entry;
  });
  if (max_results > 0 && out.size() > max_results) out.resize(max_results);
  return out;
}

}  // namespace dlvins::loop
