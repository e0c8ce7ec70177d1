#include "dlvins/dnn/checkpoint.h"

#include <array>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <variant>

#include <caffe2/serialize/inline_container.h>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <torch/serialize.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/tensor_file.h"

namespace dlvins::dnn {
namespace {

// A reader of PyTorch's zip checkpoints: the archive through caffe2's PyTorchStreamReader, the
// `data.pkl` record through a small interpreter of the pickle opcodes torch.save (protocol 2) and
// torch::pickle_save emit. Only what a state dict needs is modelled: None, bools, ints, floats,
// strings, tuples, lists, dicts (OrderedDict included), globals and tensors.

struct Value;
using ValuePtr = std::shared_ptr<Value>;

struct Global {
  std::string module, name;
  std::string full() const { return module + "." + name; }
};

struct Value {
  enum class Kind { None, Bool, Int, Float, String, Tuple, List, Dict, Global, Tensor, Mark, Object };
  Kind kind = Kind::None;
  bool b = false;
  int64_t i = 0;
  double f = 0.0;
  std::string s;
  std::vector<ValuePtr> items;                         // Tuple, List
  std::vector<std::pair<ValuePtr, ValuePtr>> entries;  // Dict
  dnn::Global global;                                  // Global; Object: its class
  torch::Tensor tensor;
};

ValuePtr make(Value::Kind k) {
  auto v = std::make_shared<Value>();
  v->kind = k;
  return v;
}

class BadPickle : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

uint32_t crc32(const uint8_t* data, size_t n) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = table[(c ^ data[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

/// CRC-32 of every entry from the zip central directory, keyed by the name without its top-level
/// folder ("archive/data/0" -> "data/0"). LibTorch's zip reader does not check them, so we do.
/// Empty when the directory cannot be parsed here (e.g. ZIP64); the zip reader then reports it.
std::map<std::string, uint32_t> zipCrcs(const std::string& bytes) {
  std::map<std::string, uint32_t> out;
  const auto u16 = [&](size_t o) {
    return static_cast<uint32_t>(static_cast<uint8_t>(bytes[o])) |
           (static_cast<uint32_t>(static_cast<uint8_t>(bytes[o + 1])) << 8);
  };
  const auto u32 = [&](size_t o) { return u16(o) | (u16(o + 2) << 16); };
  if (bytes.size() < 22) return out;
  size_t eocd = std::string::npos;
  for (size_t o = bytes.size() - 22;; --o) {
    if (u32(o) == 0x06054b50u) {
      eocd = o;
      break;
    }
    if (o == 0 || bytes.size() - o > 22 + 65535) break;
  }
  if (eocd == std::string::npos) return out;
  const uint32_t entries = u16(eocd + 10);
  size_t p = u32(eocd + 16);
  for (uint32_t e = 0; e < entries; ++e) {
    if (p + 46 > bytes.size() || u32(p) != 0x02014b50u) return {};
    const uint32_t crc = u32(p + 16);
    const size_t name_len = u16(p + 28), extra = u16(p + 30), comment = u16(p + 32);
    if (p + 46 + name_len > bytes.size()) return {};
    std::string name = bytes.substr(p + 46, name_len);
    if (const auto slash = name.find('/'); slash != std::string::npos) name.erase(0, slash + 1);
    out[name] = crc;
    p += 46 + name_len + extra + comment;
  }
  return out;
}

void checkCrc(const std::map<std::string, uint32_t>& crcs, const std::string& record, const void* data, size_t n) {
  const auto it = crcs.find(record);
  if (it == crcs.end()) return;
  if (crc32(static_cast<const uint8_t*>(data), n) != it->second) throw BadPickle("CRC-32 mismatch in record " + record);
}

class Unpickler {
 public:
  Unpickler(const uint8_t* data, size_t size, caffe2::serialize::PyTorchStreamReader& zip,
            const std::map<std::string, uint32_t>& crcs)
      : p_(data), end_(data + size), zip_(zip), crcs_(crcs) {}

  ValuePtr run() {
    while (true) {
      const uint8_t op = u8();
      switch (op) {
        case 0x80:
          u8();
          break;  // PROTO
        case 0x95:
          bytes(8);
          break;     // FRAME (protocol 4)
        case 'c': {  // GLOBAL module\nname\n
          auto g = make(Value::Kind::Global);
          g->global.module = line();
          g->global.name = line();
          push(g);
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          auto name = pop(), module = pop();
          auto g = make(Value::Kind::Global);
          g->global = {module->s, name->s};
          push(g);
          break;
        }
        case 'q':
          memo_[u8()] = top();
          break;  // BINPUT
        case 'r':
          memo_[u32()] = top();
          break;  // LONG_BINPUT
        case 0x94:
          memo_[memo_.size()] = top();
          break;  // MEMOIZE
        case 'h':
          push(memoGet(u8()));
          break;  // BINGET
        case 'j':
          push(memoGet(u32()));
          break;  // LONG_BINGET
        case '}':
          push(make(Value::Kind::Dict));
          break;  // EMPTY_DICT
        case ')':
          push(make(Value::Kind::Tuple));
          break;  // EMPTY_TUPLE
        case ']':
          push(make(Value::Kind::List));
          break;  // EMPTY_LIST
        case '(':
          push(make(Value::Kind::Mark));
          break;     // MARK
        case 'X': {  // BINUNICODE
          const uint32_t n = u32();
          push(str(n));
          break;
        }
        case 0x8c: {  // SHORT_BINUNICODE
          const uint8_t n = u8();
          push(str(n));
          break;
        }
        case 0x8d: {  // BINUNICODE8
          const uint64_t n = u64();
          push(str(n));
          break;
        }
        case 'J':
          pushInt(static_cast<int32_t>(u32()));
          break;  // BININT
        case 'K':
          pushInt(u8());
          break;  // BININT1
        case 'M':
          pushInt(u16());
          break;      // BININT2
        case 0x8a: {  // LONG1: little-endian two's complement
          const uint8_t n = u8();
          if (n > 8) throw BadPickle("LONG1 wider than 64 bits");
          const uint8_t* b = bytes(n);
          uint64_t v = 0;
          for (int k = 0; k < n; ++k) v |= static_cast<uint64_t>(b[k]) << (8 * k);
          if (n > 0 && n < 8 && (b[n - 1] & 0x80)) v |= ~uint64_t{0} << (8 * n);
          pushInt(static_cast<int64_t>(v));
          break;
        }
        case 'G': {  // BINFLOAT, big-endian double
          const uint8_t* b = bytes(8);
          uint64_t v = 0;
          for (int k = 0; k < 8; ++k) v = (v << 8) | b[k];
          auto x = make(Value::Kind::Float);
          std::memcpy(&x->f, &v, sizeof v);
          push(x);
          break;
        }
        case 0x88:
          pushBool(true);
          break;  // NEWTRUE
        case 0x89:
          pushBool(false);
          break;  // NEWFALSE
        case 'N':
          push(make(Value::Kind::None));
          break;
        case 't': {  // TUPLE
          auto t = make(Value::Kind::Tuple);
          t->items = popToMark();
          push(t);
          break;
        }
        case 0x85:
        case 0x86:
        case 0x87: {  // TUPLE1..3
          auto t = make(Value::Kind::Tuple);
          const int n = op - 0x84;
          t->items.resize(static_cast<size_t>(n));
          for (int k = n - 1; k >= 0; --k) t->items[static_cast<size_t>(k)] = pop();
          push(t);
          break;
        }
        case 'R': {  // REDUCE
          auto args = pop(), callable = pop();
          push(reduce(callable, args));
          break;
        }
        case 'Q': {  // BINPERSID
          push(persistentLoad(pop()));
          break;
        }
        case 's': {  // SETITEM
          auto v = pop(), k = pop();
          dictOf(top())->entries.emplace_back(k, v);
          break;
        }
        case 'u': {  // SETITEMS
          auto kv = popToMark();
          if (kv.size() % 2) throw BadPickle("SETITEMS with an odd number of items");
          auto d = dictOf(top());
          for (size_t k = 0; k < kv.size(); k += 2) d->entries.emplace_back(kv[k], kv[k + 1]);
          break;
        }
        case 'a': {  // APPEND
          auto v = pop();
          listOf(top())->items.push_back(v);
          break;
        }
        case 'e': {  // APPENDS
          auto vs = popToMark();
          auto l = listOf(top());
          l->items.insert(l->items.end(), vs.begin(), vs.end());
          break;
        }
        case 'b': {  // BUILD: only OrderedDict's _metadata (and objects we keep opaque) occur
          pop();     // the state is not needed to read tensors
          break;
        }
        case '0':
          pop();
          break;  // POP
        case '.':
          return pop();  // STOP
        default:
          throw BadPickle(fmt::format("unsupported pickle opcode 0x{:02x}", op));
      }
    }
  }

 private:
  uint8_t u8() {
    if (p_ >= end_) throw BadPickle("pickle data ends early");
    return *p_++;
  }
  const uint8_t* bytes(size_t n) {
    if (static_cast<size_t>(end_ - p_) < n) throw BadPickle("pickle data ends early");
    const uint8_t* b = p_;
    p_ += n;
    return b;
  }
  uint16_t u16() {
    const uint8_t* b = bytes(2);
    return static_cast<uint16_t>(b[0] | (b[1] << 8));
  }
  uint32_t u32() {
    const uint8_t* b = bytes(4);
    return static_cast<uint32_t>(b[0]) | (static_cast<uint32_t>(b[1]) << 8) | (static_cast<uint32_t>(b[2]) << 16) |
           (static_cast<uint32_t>(b[3]) << 24);
  }
  uint64_t u64() {
    const uint64_t lo = u32();
    const uint64_t hi = u32();
    return lo | (hi << 32);
  }
  std::string line() {
    std::string s;
    while (true) {
      const char c = static_cast<char>(u8());
      if (c == '\n') return s;
      s.push_back(c);
    }
  }
  ValuePtr str(uint64_t n) {
    auto v = make(Value::Kind::String);
    const uint8_t* b = bytes(static_cast<size_t>(n));
    v->s.assign(reinterpret_cast<const char*>(b), static_cast<size_t>(n));
    return v;
  }
  void push(ValuePtr v) { stack_.push_back(std::move(v)); }
  void pushInt(int64_t x) {
    auto v = make(Value::Kind::Int);
    v->i = x;
    push(v);
  }
  void pushBool(bool x) {
    auto v = make(Value::Kind::Bool);
    v->b = x;
    push(v);
  }
  ValuePtr pop() {
    if (stack_.empty()) throw BadPickle("pickle stack underflow");
    auto v = std::move(stack_.back());
    stack_.pop_back();
    return v;
  }
  const ValuePtr& top() const {
    if (stack_.empty()) throw BadPickle("pickle stack underflow");
    return stack_.back();
  }
  ValuePtr memoGet(uint64_t k) const {
    const auto it = memo_.find(k);
    if (it == memo_.end()) throw BadPickle("pickle memo key not found");
    return it->second;
  }
  std::vector<ValuePtr> popToMark() {
    std::vector<ValuePtr> out;
    while (true) {
      auto v = pop();
      if (v->kind == Value::Kind::Mark) break;
      out.push_back(std::move(v));
    }
    return {out.rbegin(), out.rend()};
  }
  static const ValuePtr& dictOf(const ValuePtr& v) {
    if (v->kind != Value::Kind::Dict) throw BadPickle("SETITEM on something that is not a dict");
    return v;
  }
  static const ValuePtr& listOf(const ValuePtr& v) {
    if (v->kind != Value::Kind::List) throw BadPickle("APPEND on something that is not a list");
    return v;
  }

  static int64_t toInt(const ValuePtr& v) {
    if (v->kind == Value::Kind::Int) return v->i;
    if (v->kind == Value::Kind::Bool) return v->b;
    throw BadPickle("expected an int");
  }
  static std::vector<int64_t> toInts(const ValuePtr& v) {
    if (v->kind != Value::Kind::Tuple && v->kind != Value::Kind::List) throw BadPickle("expected a tuple of ints");
    std::vector<int64_t> out;
    for (const auto& x : v->items) out.push_back(toInt(x));
    return out;
  }

  ValuePtr reduce(const ValuePtr& callable, const ValuePtr& args) {
    if (callable->kind != Value::Kind::Global || args->kind != Value::Kind::Tuple)
      throw BadPickle("REDUCE of something that is not a global");
    const std::string f = callable->global.full();
    const auto& a = args->items;
    if (f == "collections.OrderedDict") return make(Value::Kind::Dict);
    // TorchScript's pickler (torch::pickle_save) tags containers: restore_type_tag(value, type) and
    // build_{int,double,bool,tensor}list(list).
    if (f == "torch.jit._pickle.restore_type_tag" ||
        (callable->global.module == "torch.jit._pickle" && callable->global.name.rfind("build_", 0) == 0)) {
      if (a.empty()) throw BadPickle("malformed " + f + " arguments");
      return a[0];
    }
    if (f == "torch._utils._rebuild_tensor_v2" || f == "torch._utils._rebuild_tensor") {
      // (storage, storage_offset, size, stride, [requires_grad, backward_hooks, [metadata]])
      if (a.size() < 4 || a[0]->kind != Value::Kind::Tensor) throw BadPickle("malformed _rebuild_tensor_v2 arguments");
      const int64_t offset = toInt(a[1]);
      const auto size = toInts(a[2]);
      const auto stride = toInts(a[3]);
      if (size.size() != stride.size()) throw BadPickle("tensor size and stride differ in length");
      const torch::Tensor& storage = a[0]->tensor;
      int64_t last = offset;  // the last element the view touches must lie in the storage
      bool empty = false;
      for (size_t k = 0; k < size.size(); ++k) {
        if (size[k] < 0 || stride[k] < 0) throw BadPickle("negative tensor size or stride");
        if (size[k] == 0) empty = true;
        last += (size[k] - 1) * stride[k];
      }
      if (offset < 0 || (!empty && last >= storage.numel())) throw BadPickle("tensor view exceeds its storage");
      auto v = make(Value::Kind::Tensor);
      v->tensor = storage.as_strided(size, stride, offset);
      return v;
    }
    if (f == "torch._tensor._rebuild_from_type_v2") {
      // Newer torch.save of a bare tensor: (func, type, func_args, state) -> func(*func_args) as `type`.
      if (a.size() < 3 || a[0]->kind != Value::Kind::Global || a[2]->kind != Value::Kind::Tuple)
        throw BadPickle("malformed _rebuild_from_type_v2 arguments");
      if (a[1]->kind != Value::Kind::Global ||
          (a[1]->global.full() != "torch.Tensor" && a[1]->global.full() != "torch.nn.parameter.Parameter"))
        throw BadPickle("_rebuild_from_type_v2 of a tensor subclass");
      return reduce(a[0], a[2]);
    }
    if (f == "torch._utils._rebuild_parameter") {
      if (a.empty() || a[0]->kind != Value::Kind::Tensor) throw BadPickle("malformed _rebuild_parameter arguments");
      return a[0];
    }
    // Anything else (e.g. a backward-hooks OrderedDict, torch.Size) becomes an opaque object.
    auto o = make(Value::Kind::Object);
    o->global = callable->global;
    o->items = a;
    return o;
  }

  static torch::ScalarType storageType(const std::string& name) {
    static const std::map<std::string, torch::ScalarType> types = {
        {"FloatStorage", torch::kFloat32},     {"DoubleStorage", torch::kFloat64}, {"HalfStorage", torch::kFloat16},
        {"BFloat16Storage", torch::kBFloat16}, {"LongStorage", torch::kInt64},     {"IntStorage", torch::kInt32},
        {"ShortStorage", torch::kInt16},       {"CharStorage", torch::kInt8},      {"ByteStorage", torch::kUInt8},
        {"BoolStorage", torch::kBool}};
    const auto it = types.find(name);
    if (it == types.end()) throw BadPickle("unsupported storage type " + name);
    return it->second;
  }

  ValuePtr persistentLoad(const ValuePtr& pid) {
    // ('storage', torch.XStorage, key, location, numel)
    if (pid->kind != Value::Kind::Tuple || pid->items.size() < 5 || pid->items[0]->s != "storage" ||
        pid->items[1]->kind != Value::Kind::Global || pid->items[2]->kind != Value::Kind::String)
      throw BadPickle("unsupported persistent id");
    const std::string& key = pid->items[2]->s;
    const auto type = storageType(pid->items[1]->global.name);
    const int64_t numel = toInt(pid->items[4]);
    auto& cached = storages_[key];
    if (!cached.defined()) {
      const std::string record = "data/" + key;
      if (!zip_.hasRecord(record)) throw BadPickle("storage record " + record + " is missing");
      auto [data, nbytes] = zip_.getRecord(record);
      checkCrc(crcs_, record, data.get(), nbytes);
      const size_t want = static_cast<size_t>(numel) * c10::elementSize(type);
      if (numel < 0 || nbytes < want)
        throw BadPickle(fmt::format("storage {} holds {} bytes, expected {}", record, nbytes, want));
      cached = torch::empty({numel}, torch::TensorOptions().dtype(type));
      if (want) std::memcpy(cached.data_ptr(), data.get(), want);
    }
    auto v = make(Value::Kind::Tensor);
    v->tensor = cached;
    return v;
  }

  const uint8_t* p_;
  const uint8_t* end_;
  caffe2::serialize::PyTorchStreamReader& zip_;
  const std::map<std::string, uint32_t>& crcs_;
  std::vector<ValuePtr> stack_;
  std::map<uint64_t, ValuePtr> memo_;
  std::map<std::string, torch::Tensor> storages_;
};

InputError checkpointError(const std::filesystem::path& file, const std::string& what) {
  return InputError(what, {file.string(), 0, "checkpoint"});
}

/// The string -> tensor entries of a dict value; unwraps {"state_dict": {...}} / {"model": {...}}.
StateDict collectTensors(const ValuePtr& root, const std::filesystem::path& file) {
  if (root->kind != Value::Kind::Dict)
    throw checkpointError(file, "checkpoint is not a dict of tensors (a whole pickled model or a single tensor?)");
  for (const char* wrapper : {"state_dict", "model"})
    for (const auto& [k, v] : root->entries)
      if (k->kind == Value::Kind::String && k->s == wrapper && v->kind == Value::Kind::Dict)
        return collectTensors(v, file);
  StateDict dict;
  for (const auto& [k, v] : root->entries)
    if (k->kind == Value::Kind::String && v->kind == Value::Kind::Tensor) dict[k->s] = v->tensor;
  if (dict.empty()) throw checkpointError(file, "checkpoint holds no named tensors");
  return dict;
}

}  // namespace

namespace {

/// The unpickled `data.pkl` of a zip file written by torch.save (its tensors are copies: they
/// outlive the archive). InputError naming the file for anything unreadable.
ValuePtr readRoot(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw checkpointError(file, "checkpoint file not found");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw checkpointError(file, "cannot open checkpoint");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    std::istringstream stream(bytes);
    caffe2::serialize::PyTorchStreamReader zip(&stream);
    if (!zip.hasRecord("data.pkl"))
      throw checkpointError(file, "zip archive has no data.pkl: not a PyTorch checkpoint");
    const auto crcs = zipCrcs(bytes);
    auto [data, size] = zip.getRecord("data.pkl");
    checkCrc(crcs, "data.pkl", data.get(), size);
    Unpickler unpickler(static_cast<const uint8_t*>(data.get()), size, zip, crcs);
    return unpickler.run();
  } catch (const InputError&) {
    throw;
  } catch (const BadPickle& e) {
    throw checkpointError(file, fmt::format("corrupt checkpoint: {}", e.what()));
  } catch (const std::exception& e) {
    // c10::Error from the zip reader (truncated file, not a zip, CRC mismatch): first line only.
    std::string msg = e.what();
    if (const auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    throw checkpointError(file, fmt::format("not a readable PyTorch zip checkpoint ({})", msg));
  }
}

}  // namespace

StateDict loadCheckpoint(const std::filesystem::path& file) { return collectTensors(readRoot(file), file); }

TensorFile loadTensorFile(const std::filesystem::path& file, const std::string& key) {
  const ValuePtr root = readRoot(file);
  torch::Tensor t;
  if (root->kind == Value::Kind::Tensor && key.empty()) {
    t = root->tensor;
  } else if (root->kind == Value::Kind::Dict) {
    const StateDict dict = collectTensors(root, file);
    if (!key.empty())
      t = requireTensor(dict, key, {}, file);
    else if (dict.size() == 1)
      t = dict.begin()->second;
    else
      throw checkpointError(file, fmt::format("file holds {} tensors, expected one", dict.size()));
  } else {
    throw checkpointError(file, key.empty() ? "file holds no tensor" : "file is not a dict of tensors");
  }
  if (!t.is_floating_point()) throw checkpointError(file, "tensor is not floating point");
  const auto f = t.to(torch::kFloat32).contiguous();
  TensorFile out;
  out.shape = f.sizes().vec();
  out.values.assign(f.data_ptr<float>(), f.data_ptr<float>() + f.numel());
  return out;
}

void saveCheckpoint(const StateDict& dict, const std::filesystem::path& file) {
  c10::Dict<std::string, torch::Tensor> d;
  for (const auto& [k, v] : dict) d.insert(k, v.contiguous());
  const auto bytes = torch::pickle_save(c10::IValue(d));
  std::ofstream out(file, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw InputError("cannot write checkpoint", {file.string(), 0, "checkpoint"});
}

const torch::Tensor& requireTensor(const StateDict& dict, const std::string& key, const std::vector<int64_t>& shape,
                                   const std::filesystem::path& file) {
  const auto it = dict.find(key);
  if (it == dict.end()) throw InputError("checkpoint has no tensor of this name", {file.string(), 0, key});
  if (!shape.empty() && it->second.sizes().vec() != shape)
    throw InputError(fmt::format("tensor has shape [{}], expected [{}]", fmt::join(it->second.sizes().vec(), ", "),
                                 fmt::join(shape, ", ")),
                     {file.string(), 0, key});
  return it->second;
}

}  // namespace dlvins::dnn
