#include "dlvins/dnn/onnx_reader.h"

#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::onnx {
namespace {

// Protobuf wire types.
constexpr int kVarint = 0, kFixed64 = 1, kBytes = 2, kFixed32 = 5;

/// A bounded view of protobuf bytes; every read checks the bounds (a truncated file is an
/// InputError, never a read past the end).
class Wire {
 public:
  Wire(const char* begin, const char* end, const std::string& what) : p_(begin), end_(end), what_(what) {}
  bool done() const { return p_ >= end_; }

  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p_ >= end_) fail("truncated varint");
      const auto b = static_cast<uint8_t>(*p_++);
      v |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    fail("varint longer than 10 bytes");
  }
  /// Reads a field key: (field number, wire type).
  std::pair<uint64_t, int> key() {
    const uint64_t k = varint();
    return {k >> 3, static_cast<int>(k & 7)};
  }
  Wire bytes() {
    const uint64_t n = varint();
    if (n > static_cast<uint64_t>(end_ - p_)) fail("length-delimited field runs past the end");
    Wire sub(p_, p_ + n, what_);
    p_ += n;
    return sub;
  }
  std::string string() {
    Wire w = bytes();
    return {w.p_, w.end_};
  }
  void skip(int wire_type) {
    switch (wire_type) {
      case kVarint:
        varint();
        break;
      case kFixed64:
        advance(8);
        break;
      case kBytes:
        bytes();
        break;
      case kFixed32:
        advance(4);
        break;
      default:
        fail(fmt::format("unsupported wire type {}", wire_type));
    }
  }
  float fixed32f() {
    float f;
    if (end_ - p_ < 4) fail("truncated float");
    std::memcpy(&f, p_, 4);
    p_ += 4;
    return f;
  }
  const char* begin() const { return p_; }
  std::size_t size() const { return static_cast<std::size_t>(end_ - p_); }
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(fmt::format("not a valid ONNX file ({})", why), {what_, 0, ""});
  }

 private:
  void advance(std::ptrdiff_t n) {
    if (end_ - p_ < n) fail("truncated fixed-size field");
    p_ += n;
  }
  const char* p_;
  const char* end_;
  const std::string& what_;
};

Initializer parseTensor(Wire w, const std::string& what) {
  Initializer t;
  std::string raw;
  bool external = false;
  while (!w.done()) {
    const auto [field, type] = w.key();
    if (field == 1 && type == kVarint) {
      t.dims.push_back(static_cast<int64_t>(w.varint()));
    } else if (field == 1 && type == kBytes) {  // packed dims
      Wire p = w.bytes();
      while (!p.done()) t.dims.push_back(static_cast<int64_t>(p.varint()));
    } else if (field == 2 && type == kVarint) {
      t.data_type = static_cast<int>(w.varint());
    } else if (field == 4 && type == kBytes) {  // packed float_data
      Wire p = w.bytes();
      while (!p.done()) t.data.push_back(p.fixed32f());
    } else if (field == 4 && type == kFixed32) {
      t.data.push_back(w.fixed32f());
    } else if (field == 8 && type == kBytes) {
      t.name = w.string();
    } else if (field == 9 && type == kBytes) {
      raw = w.string();
    } else if (field == 13 && type == kBytes) {
      external = true;
      w.skip(type);
    } else {
      w.skip(type);
    }
  }
  if (t.data_type == 1) {
    if (external)
      throw InputError(fmt::format("initializer '{}' keeps its data in an external file (unsupported)", t.name),
                       {what, 0, ""});
    if (!raw.empty()) {
      if (raw.size() % 4 != 0)
        throw InputError(fmt::format("initializer '{}' has {} raw bytes, not a float count", t.name, raw.size()),
                         {what, 0, ""});
      t.data.resize(raw.size() / 4);
      std::memcpy(t.data.data(), raw.data(), raw.size());  // little-endian, as ONNX stores it
    }
    if (static_cast<int64_t>(t.data.size()) != t.numel())
      throw InputError(
          fmt::format("initializer '{}' holds {} floats, its dims say {}", t.name, t.data.size(), t.numel()),
          {what, 0, ""});
  }
  return t;
}

Node parseNode(Wire w) {
  Node n;
  while (!w.done()) {
    const auto [field, type] = w.key();
    if (type != kBytes) {
      w.skip(type);
      continue;
    }
    switch (field) {
      case 1:
        n.inputs.push_back(w.string());
        break;
      case 2:
        n.outputs.push_back(w.string());
        break;
      case 3:
        n.name = w.string();
        break;
      case 4:
        n.op_type = w.string();
        break;
      default:
        w.skip(type);
    }
  }
  return n;
}

/// ValueInfoProto: only its name (field 1).
std::string valueName(Wire w) {
  std::string name;
  while (!w.done()) {
    const auto [field, type] = w.key();
    if (field == 1 && type == kBytes)
      name = w.string();
    else
      w.skip(type);
  }
  return name;
}

Graph parseGraph(Wire w, const std::string& what) {
  Graph g;
  while (!w.done()) {
    const auto [field, type] = w.key();
    if (type != kBytes) {
      w.skip(type);
      continue;
    }
    switch (field) {
      case 1:
        g.nodes.push_back(parseNode(w.bytes()));
        break;
      case 5:
        g.initializers.push_back(parseTensor(w.bytes(), what));
        break;
      case 11:
        g.inputs.push_back(valueName(w.bytes()));
        break;
      case 12:
        g.outputs.push_back(valueName(w.bytes()));
        break;
      default:
        w.skip(type);
    }
  }
  return g;
}

}  // namespace

int64_t Initializer::numel() const {
  // -1 for a negative dimension or a product beyond int64 (never equal to a real data size).
  int64_t n = 1;
  for (const int64_t d : dims) {
    if (d < 0 || (d > 0 && n > std::numeric_limits<int64_t>::max() / d)) return -1;
    n *= d;
  }
  return n;
}

const Initializer* Graph::initializer(const std::string& name) const {
  for (const auto& i : initializers)
    if (i.name == name) return &i;
  return nullptr;
}

Graph parseOnnx(const std::string& bytes, const std::string& what) {
  Wire w(bytes.data(), bytes.data() + bytes.size(), what);
  bool have_graph = false;
  Graph g;
  while (!w.done()) {
    const auto [field, type] = w.key();
    if (field == 7 && type == kBytes) {  // ModelProto.graph
      g = parseGraph(w.bytes(), what);
      have_graph = true;
    } else {
      w.skip(type);
    }
  }
  if (!have_graph || (g.nodes.empty() && g.initializers.empty())) w.fail("no graph");
  return g;
}

Graph readOnnx(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(std::string("cannot open the ONNX file"), {file.string(), 0, ""});
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parseOnnx(bytes, file.string());
}

}  // namespace dlvins::onnx
