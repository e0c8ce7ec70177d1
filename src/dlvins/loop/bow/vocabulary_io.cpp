// Vocabulary::save / load: our own little-endian binary format (see vocabulary.h).
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include <fmt/format.h>

#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/loop/bow/vocabulary.h"

namespace dlvins::loop {
namespace {

constexpr char kMagic[8] = {'D', 'L', 'V', 'B', 'O', 'W', 'v', 'c'};
constexpr std::uint32_t kVersion = 1;

std::uint64_t fnv1a64(const std::uint8_t* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

class Writer {
 public:
  void bytes(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
  template <class T>
  void le(T v) {  // unsigned integers, little-endian whatever the host
    for (std::size_t i = 0; i < sizeof(T); ++i) out_.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  void f32(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    le(u);
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::vector<std::uint8_t>& data, const std::string& file) : data_(data), file_(file) {}
  /// InputError (field "size") when fewer than n bytes remain.
  void need(std::size_t n, const char* what) const {
    if (data_.size() - pos_ < n)
      throw InputError(
          fmt::format("truncated vocabulary file: {} bytes, ends inside {} (at byte {})", data_.size(), what, pos_),
          {file_, 0, "size"});
  }
  template <class T>
  T le(const char* what) {
    need(sizeof(T), what);
    T v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<T>(static_cast<T>(data_[pos_ + i]) << (8 * i));
    pos_ += sizeof(T);
    return v;
  }
  float f32(const char* what) {
    const std::uint32_t u = le<std::uint32_t>(what);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  const std::uint8_t* take(std::size_t n, const char* what) {
    need(n, what);
    const std::uint8_t* p = data_.data() + pos_;
    pos_ += n;
    return p;
  }
  std::size_t pos() const { return pos_; }

 private:
  const std::vector<std::uint8_t>& data_;
  const std::string& file_;
  std::size_t pos_ = 0;
};

}  // namespace

void Vocabulary::save(const std::filesystem::path& file) const {
  Writer w;
  w.bytes(kMagic, sizeof kMagic);
  w.le<std::uint32_t>(kVersion);
  const std::string type = descriptorType();
  w.le<std::uint8_t>(static_cast<std::uint8_t>(type.size()));
  w.bytes(type.data(), type.size());
  w.le<std::uint32_t>(256);
  w.le<std::uint32_t>(static_cast<std::uint32_t>(k_));
  w.le<std::uint32_t>(static_cast<std::uint32_t>(levels_));
  w.le<std::uint32_t>(static_cast<std::uint32_t>(nodes()));
  w.le<std::uint32_t>(static_cast<std::uint32_t>(words()));
  w.str().reserve(w.str().size() + (nodes() * 36) + words() * 4 + 8);
  for (std::size_t i = 1; i < nodes(); ++i) {
    w.le<std::uint32_t>(parent_[i]);
    for (const std::uint64_t part : centres_[i]) w.le<std::uint64_t>(part);
  }
  for (const float f : weights_) w.f32(f);
  const std::uint64_t sum = fnv1a64(reinterpret_cast<const std::uint8_t*>(w.str().data()), w.str().size());
  w.le<std::uint64_t>(sum);
  writeFileAtomically(file, w.str());
}

Vocabulary Vocabulary::load(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError("cannot open the vocabulary file (missing or unreadable)", {name, 0, "vocabulary"});
  const std::vector<std::uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Reader r(data, name);

  r.need(sizeof kMagic, "the magic");
  if (std::memcmp(r.take(sizeof kMagic, "the magic"), kMagic, sizeof kMagic) != 0)
    throw InputError("not a dlvins vocabulary (bad magic; expected \"DLVBOWvc\")", {name, 0, "magic"});
  if (const auto version = r.le<std::uint32_t>("the version"); version != kVersion)
    throw InputError(fmt::format("unsupported vocabulary version {} (this build reads version {})", version, kVersion),
                     {name, 0, "version"});
  const auto type_size = r.le<std::uint8_t>("the descriptor type");
  const std::uint8_t* type_bytes = r.take(type_size, "the descriptor type");
  const std::string type(reinterpret_cast<const char*>(type_bytes), type_size);
  const auto bits = r.le<std::uint32_t>("the descriptor size");
  if (type != kBrief256 || bits != 256)
    throw InputError(fmt::format("vocabulary of descriptor type '{}' ({} bits); dlvins's BoW needs '{}' (256 bits)",
                                 type, bits, kBrief256),
                     {name, 0, "descriptor_type"});
  Vocabulary v;
  v.k_ = static_cast<int>(r.le<std::uint32_t>("the header"));
  v.levels_ = static_cast<int>(r.le<std::uint32_t>("the header"));
  const auto n_nodes = r.le<std::uint32_t>("the header");
  const auto n_words = r.le<std::uint32_t>("the header");
  if (v.k_ < 2 || v.k_ > 255 || v.levels_ < 1 || v.levels_ > 16 || n_nodes < 2 || n_words < 1 || n_words >= n_nodes)
    throw InputError(
        fmt::format("corrupt header: k {}, levels {}, {} nodes, {} words", v.k_, v.levels_, n_nodes, n_words),
        {name, 0, "tree"});
  const std::size_t expected =
      r.pos() + (static_cast<std::size_t>(n_nodes) - 1) * 36 + static_cast<std::size_t>(n_words) * 4 + 8;
  if (data.size() != expected)
    throw InputError(
        fmt::format("{} vocabulary file: {} bytes, the header announces {} ({} nodes, {} words)",
                    data.size() < expected ? "truncated" : "oversized", data.size(), expected, n_nodes, n_words),
        {name, 0, "size"});
  const std::uint64_t sum = fnv1a64(data.data(), data.size() - 8);
  std::uint64_t stored = 0;
  for (int i = 0; i < 8; ++i) stored |= static_cast<std::uint64_t>(data[data.size() - 8 + i]) << (8 * i);
  if (sum != stored) throw InputError("checksum mismatch: the vocabulary file is corrupt", {name, 0, "checksum"});

  v.parent_.resize(n_nodes);
  v.centres_.resize(n_nodes);
  v.parent_[0] = 0;
  v.centres_[0] = BriefDescriptor{};
  for (std::size_t i = 1; i < n_nodes; ++i) {
    v.parent_[i] = r.le<std::uint32_t>("the nodes");
    for (auto& part : v.centres_[i]) part = r.le<std::uint64_t>("the nodes");
  }
  if (const std::string why = v.finalize(); !why.empty())
    throw InputError("corrupt vocabulary tree: " + why, {name, 0, "tree"});
  if (v.words() != n_words)
    throw InputError(
        fmt::format("corrupt vocabulary tree: {} leaves, the header announces {} words", v.words(), n_words),
        {name, 0, "tree"});
  v.weights_.resize(n_words);
  for (auto& f : v.weights_) {
    f = r.f32("the weights");
    if (!(f >= 0.0f) || !std::isfinite(f))
      throw InputError("corrupt vocabulary: a word weight is negative or not finite", {name, 0, "tree"});
  }
  return v;
}

}  // namespace dlvins::loop
