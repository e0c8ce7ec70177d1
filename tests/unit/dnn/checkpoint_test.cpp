// The checkpoint reader against independent truth: the official ALIKED files against the re-saved
// plain copies that LibTorch's own pickle_load reads, the element counts of PROVENANCE.md, the
// published SHA-256 test vectors and SHA256SUMS, and a hand-assembled pickle.
#include <fstream>
#include <sstream>

#include <caffe2/serialize/inline_container.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/serialize.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/checkpoint.h"
#include "dlvins/dnn/sha256.h"
#include "support/test_paths.h"

namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using dlvins::InputError;
using dlvins::dnn::loadCheckpoint;
using dlvins::dnn::StateDict;
using ::testing::HasSubstr;

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

StateDict pickleLoadPlain(const fs::path& p) {
  const std::string s = readBytes(p);
  const auto v = torch::pickle_load(std::vector<char>(s.begin(), s.end()));
  StateDict d;
  for (const auto& e : v.toGenericDict()) d[e.key().toStringRef()] = e.value().toTensor();
  return d;
}

/// The message of the InputError `f` throws ("" when none).
template <class F>
std::string inputError(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, OfficialAlikedFilesEqualTheirPlainCopies) {
  DLVINS_REQUIRE_SHARED();
  // Element counts including the BatchNorm buffers, from ../shared/models/PROVENANCE.md.
  const std::map<std::string, int64_t> elements = {
      {"n16", 678324}, {"n16rot", 678324}, {"n32", 980468}, {"t16", 192588}};
  for (const auto& [variant, count] : elements) {
    const auto dir = t::sharedDir() / "models/aliked";
    const StateDict ours = loadCheckpoint(dir / ("aliked-" + variant + ".pth"));
    const StateDict ref = pickleLoadPlain(dir / "libtorch_plain" / ("aliked-" + variant + ".plain.pth"));
    ASSERT_EQ(ours.size(), 76u) << variant;
    ASSERT_EQ(ref.size(), 76u) << variant;
    int64_t n = 0;
    for (const auto& [key, tensor] : ref) {
      ASSERT_TRUE(ours.count(key)) << variant << " " << key;
      const auto& mine = ours.at(key);
      EXPECT_EQ(mine.scalar_type(), tensor.scalar_type()) << key;
      EXPECT_EQ(mine.sizes(), tensor.sizes()) << key;
      EXPECT_TRUE(torch::equal(mine, tensor)) << variant << " " << key;
      n += mine.numel();
    }
    EXPECT_EQ(n, count) << variant;
  }
}

TEST(Checkpoint, XFeatExportLoads) {
  DLVINS_REQUIRE_SHARED();
  const StateDict d = loadCheckpoint(t::sharedDir() / "models/xfeat/xfeat_bnfused_from_onnx.pt");
  // 27 convolutions (PROVENANCE.md): the weights of 22 BasicLayers and 5 plain convs with biases.
  int convs = 0;
  for (const auto& [k, v] : d)
    if (v.dim() == 4) ++convs;
  EXPECT_EQ(convs, 27);
  EXPECT_EQ(dlvins::dnn::requireTensor(d, "keypoint_head.3.weight", {65, 64, 1, 1}, "x").scalar_type(),
            torch::kFloat32);
}

TEST(Checkpoint, SaveLoadRoundTripKeepsDtypesShapesAndViews) {
  const auto dir = t::makeTempDir("ckpt");
  StateDict d;
  d["a"] = torch::arange(12, torch::kFloat32).view({3, 4});
  d["b"] = torch::arange(24, torch::kFloat64).view({2, 3, 4}).transpose(0, 2);  // not contiguous
  d["c"] = torch::tensor(int64_t{7});                                           // 0-dim (num_batches_tracked)
  d["d"] = torch::tensor({1, 0, 1}, torch::kUInt8).to(torch::kBool);
  d["e"] = torch::arange(5, torch::kInt32);
  dlvins::dnn::saveCheckpoint(d, dir / "x.pt");
  const StateDict r = loadCheckpoint(dir / "x.pt");
  ASSERT_EQ(r.size(), d.size());
  for (const auto& [k, v] : d) {
    EXPECT_EQ(r.at(k).scalar_type(), v.scalar_type()) << k;
    EXPECT_TRUE(torch::equal(r.at(k), v)) << k;
  }
}

// A zip checkpoint with a hand-written pickle: {"state_dict": OrderedDict(w, v) with _metadata set
// by BUILD, "lr": 0.5 (BINFLOAT), "epoch": 10000 (LONG1)}; w and v are views of one storage.
std::string handPickle() {
  using namespace std::string_literals;
  std::string p;
  const auto u = [&](const std::string& s) {
    p += 'X';
    const uint32_t n = static_cast<uint32_t>(s.size());
    for (int k = 0; k < 4; ++k) p += static_cast<char>((n >> (8 * k)) & 0xff);
    p += s;
  };
  const auto su = [&](const std::string& s) {
    p += '\x8c';
    p += static_cast<char>(s.size());
    p += s;
  };
  const auto od = [&] { p += "ccollections\nOrderedDict\n)R"s; };
  p += "\x80\x02}q\x00"s;
  u("state_dict");
  od();
  p += "q\x01("s;
  su("w");
  p += "ctorch._utils\n_rebuild_tensor_v2\nq\x02("s;
  p += "("s;
  u("storage");
  p += "ctorch\nFloatStorage\n"s;
  u("0");
  u("cpu");
  p += "K\x06tQq\x03"s;                           // persistent id -> storage, memo 3
  p += "K\x00K\x02K\x03\x86K\x03K\x01\x86\x89"s;  // offset 0, size (2,3), stride (3,1), False
  od();
  p += "tRr\x04\x00\x00\x00"s;  // LONG_BINPUT 4
  su("v");
  p += "h\x02(h\x03K\x01K\x02\x85K\x03\x85\x89"s;  // BINGET global, BINGET storage, offset 1, (2,), (3,)
  od();
  p += "tR\x94"s;  // MEMOIZE
  p += "u"s;       // SETITEMS into the OrderedDict
  p += "}"s;
  su("_metadata");
  od();
  p += "sb"s;  // BUILD with {"_metadata": OrderedDict()}
  p += "s"s;   // root["state_dict"] = od
  su("lr");
  p += "G\x3f\xe0\x00\x00\x00\x00\x00\x00s"s;  // 0.5
  su("epoch");
  p += "\x8a\x02\x10\x27s"s;  // 10000
  p += "."s;
  return p;
}

void writeZip(const fs::path& file, const std::string& pickle, const std::vector<float>& storage) {
  caffe2::serialize::PyTorchStreamWriter w(file.string());
  w.writeRecord("data.pkl", pickle.data(), pickle.size());
  w.writeRecord("data/0", storage.data(), storage.size() * sizeof(float));
  w.writeEndOfFile();
}

TEST(Checkpoint, HandWrittenPickleWithOrderedDictAndSharedStorage) {
  const auto dir = t::makeTempDir("ckpt_hand");
  writeZip(dir / "hand.pt", handPickle(), {0, 1, 2, 3, 4, 5});
  const StateDict d = loadCheckpoint(dir / "hand.pt");
  ASSERT_EQ(d.size(), 2u);
  EXPECT_TRUE(torch::equal(d.at("w"), torch::tensor({0.f, 1.f, 2.f, 3.f, 4.f, 5.f}).view({2, 3})));
  EXPECT_TRUE(torch::equal(d.at("v"), torch::tensor({1.f, 4.f})));
}

TEST(Checkpoint, BadFilesAreInputErrorsNamingTheFile) {
  const auto dir = t::makeTempDir("ckpt_bad");
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "missing.pt"); }), HasSubstr("missing.pt"));
  t::writeFile(dir / "text.pt", "this is not a zip archive\n");
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "text.pt"); }), HasSubstr("text.pt"));
  // A storage shorter than the tensor needs.
  writeZip(dir / "short.pt", handPickle(), {0, 1, 2});
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "short.pt"); }), HasSubstr("short.pt"));
  // A pickle cut before STOP.
  const std::string cut = handPickle().substr(0, 60);
  writeZip(dir / "cut.pt", cut, {0, 1, 2, 3, 4, 5});
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "cut.pt"); }), HasSubstr("cut.pt"));
  // Unknown opcode.
  writeZip(dir / "op.pt", "\x80\x02\xff.", {});
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "op.pt"); }), HasSubstr("op.pt"));

  StateDict d;
  d["a"] = torch::arange(4096, torch::kFloat32);
  dlvins::dnn::saveCheckpoint(d, dir / "good.pt");
  const std::string bytes = readBytes(dir / "good.pt");
  // Truncated to half.
  t::writeFile(dir / "truncated.pt", bytes.substr(0, bytes.size() / 2));
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "truncated.pt"); }), HasSubstr("truncated.pt"));
  // A flipped byte inside the tensor data (the zip CRC catches it).
  std::string corrupt = bytes;
  const auto pos = corrupt.find(std::string("\x00\x00\x80\x3f", 4));  // 1.0f
  ASSERT_NE(pos, std::string::npos);
  corrupt[pos + 3] = '\x40';
  t::writeFile(dir / "corrupt.pt", corrupt);
  EXPECT_THAT(inputError([&] { loadCheckpoint(dir / "corrupt.pt"); }), HasSubstr("corrupt.pt"));
}

TEST(Checkpoint, RequireTensorNamesKeyAndShape) {
  StateDict d;
  d["a"] = torch::zeros({2, 3});
  EXPECT_THAT(inputError([&] { dlvins::dnn::requireTensor(d, "b", {}, "f.pt"); }), HasSubstr("'b'"));
  EXPECT_THAT(inputError([&] { dlvins::dnn::requireTensor(d, "a", {3, 2}, "f.pt"); }), HasSubstr("[2, 3]"));
  EXPECT_NO_THROW(dlvins::dnn::requireTensor(d, "a", {2, 3}, "f.pt"));
}

TEST(Sha256, PublishedTestVectors) {
  // FIPS 180-4 / NIST CSRC examples.
  EXPECT_EQ(dlvins::dnn::sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(dlvins::dnn::sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(dlvins::dnn::sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(dlvins::dnn::sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, SharedModelsMatchSha256Sums) {
  DLVINS_REQUIRE_SHARED();
  const auto root = t::sharedDir() / "models";
  std::ifstream in(root / "SHA256SUMS");
  std::string hash, name;
  int n = 0;
  while (in >> hash >> name) {
    EXPECT_EQ(dlvins::dnn::sha256File(root / name), hash) << name;
    ++n;
  }
  EXPECT_GE(n, 10);
}

}  // namespace
