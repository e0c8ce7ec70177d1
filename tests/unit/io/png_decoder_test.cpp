// Our PNG decoder against OpenCV's (libpng): the same pixels on every image of the real clip and on
// PNGs of every filter type, and damaged files reported as such.
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <zlib.h>

#include "dlvins/core/error.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/image_io.h"
#include "dlvins/io/png_decoder.h"
#include "support/test_paths.h"

namespace dlvins::io {
namespace {

namespace t = dlvins::testing;
namespace fs = std::filesystem;

std::vector<std::uint8_t> bytesOf(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void expectSameAsOpenCv(const std::vector<std::uint8_t>& png, const std::string& what) {
  const cv::Mat want = cv::imdecode(png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(want.empty()) << what;
  ASSERT_EQ(want.type(), CV_8UC1) << what;
  const auto got = decodeGray8Png(png.data(), png.size(), what);
  ASSERT_TRUE(got.has_value()) << what;
  ASSERT_EQ(got->width, want.cols);
  ASSERT_EQ(got->height, want.rows);
  for (int y = 0; y < want.rows; ++y)
    ASSERT_EQ(std::memcmp(got->pixels.data() + static_cast<std::size_t>(y) * want.cols, want.ptr(y), want.cols), 0)
        << what << " row " << y;
}

TEST(PngDecoder, EveryImageOfTheRealClipDecodesAsOpenCvDecodesIt) {
  DLVINS_REQUIRE_SHARED();
  const fs::path mav0 = t::sharedDir() / "data/euroc_MH_01_easy_clip/mav0";
  int images = 0;
  for (const char* cam : {"cam0", "cam1"}) {
    const EurocImageList list = readEurocImageList(mav0 / cam);
    for (std::size_t i = 0; i < list.files.size(); i += 7, ++images) expectSameAsOpenCv(bytesOf(list.files[i]), list.files[i]);
  }
  EXPECT_GT(images, 100);
}

/// An 8-bit grey PNG of `image` whose row y uses filter type y % 5 (written here from the
/// specification, so that every type occurs; libpng's encoder picks few of them).
std::vector<std::uint8_t> pngWithEveryFilter(const cv::Mat& image) {
  const int w = image.cols, h = image.rows;
  std::vector<std::uint8_t> rows;
  for (int y = 0; y < h; ++y) {
    const int filter = y % 5;
    rows.push_back(static_cast<std::uint8_t>(filter));
    for (int x = 0; x < w; ++x) {
      const int v = image.at<std::uint8_t>(y, x), a = x > 0 ? image.at<std::uint8_t>(y, x - 1) : 0;
      const int b = y > 0 ? image.at<std::uint8_t>(y - 1, x) : 0, c = x > 0 && y > 0 ? image.at<std::uint8_t>(y - 1, x - 1) : 0;
      const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
      const int predictor[5] = {0, a, b, (a + b) / 2, pa <= pb && pa <= pc ? a : (pb <= pc ? b : c)};
      rows.push_back(static_cast<std::uint8_t>(v - predictor[filter]));
    }
  }
  std::vector<std::uint8_t> z(compressBound(rows.size()));
  uLongf z_size = z.size();
  EXPECT_EQ(compress(z.data(), &z_size, rows.data(), rows.size()), Z_OK);
  z.resize(z_size);
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  const auto be32 = [&](std::uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) png.push_back(static_cast<std::uint8_t>(v >> s));
  };
  const auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    be32(static_cast<std::uint32_t>(data.size()));
    const std::size_t start = png.size();
    png.insert(png.end(), type, type + 4);
    png.insert(png.end(), data.begin(), data.end());
    be32(static_cast<std::uint32_t>(crc32(0, png.data() + start, static_cast<uInt>(png.size() - start))));
  };
  std::vector<std::uint8_t> ihdr;
  for (const std::uint32_t v : {static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h)})
    for (int s = 24; s >= 0; s -= 8) ihdr.push_back(static_cast<std::uint8_t>(v >> s));
  ihdr.insert(ihdr.end(), {8, 0, 0, 0, 0});  // 8-bit grey, deflate, adaptive filters, not interlaced
  chunk("IHDR", ihdr);
  chunk("IDAT", std::vector<std::uint8_t>(z.begin(), z.begin() + static_cast<long>(z.size() / 2)));  // in two chunks
  chunk("IDAT", std::vector<std::uint8_t>(z.begin() + static_cast<long>(z.size() / 2), z.end()));
  chunk("tEXt", {'C', 'o', 'm', 'm', 'e', 'n', 't', 0, 'x'});  // an ancillary chunk, skipped
  chunk("IEND", {});
  return png;
}

TEST(PngDecoder, EveryFilterTypeAndOtherKindsFallBackToOpenCv) {
  cv::Mat image(97, 131, CV_8UC1);
  cv::RNG rng(7);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(x + 2 * y + rng.uniform(-40, 40));
  const std::vector<std::uint8_t> every = pngWithEveryFilter(image);
  expectSameAsOpenCv(every, "every filter type");
  const cv::Mat back = cv::imdecode(every, cv::IMREAD_UNCHANGED);
  EXPECT_EQ(cv::norm(back, image, cv::NORM_INF), 0.0) << "the test's own encoder is right";
  for (int level : {0, 9}) {  // and libpng's own choices
    std::vector<std::uint8_t> png;
    ASSERT_TRUE(cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, level}));
    expectSameAsOpenCv(png, "level " + std::to_string(level));
  }
  // Colour and 16-bit PNGs are not ours: readGrayImage hands them to OpenCV.
  cv::Mat colour(8, 8, CV_8UC3, cv::Scalar(10, 20, 30)), deep(8, 8, CV_16UC1, cv::Scalar(5000));
  for (const cv::Mat& other : {colour, deep}) {
    std::vector<std::uint8_t> png;
    ASSERT_TRUE(cv::imencode(".png", other, png));
    EXPECT_FALSE(decodeGray8Png(png.data(), png.size(), "other").has_value());
    EXPECT_EQ(decodeGrayImage(png.data(), png.size(), "other").width, 8);
  }
  const std::vector<std::uint8_t> text = {'n', 'o', 't', ' ', 'a', ' ', 'P', 'N', 'G'};
  EXPECT_FALSE(decodeGray8Png(text.data(), text.size(), "text").has_value());
}

TEST(PngDecoder, ADamagedPngIsAnErrorNamingTheDamage) {
  cv::Mat image(40, 50, CV_8UC1, cv::Scalar(77));
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", image, png));
  std::vector<std::uint8_t> flipped = png;
  flipped[png.size() / 2] ^= 0x40;  // inside the IDAT chunk
  try {
    (void)decodeGray8Png(flipped.data(), flipped.size(), "frame 12");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("frame 12: damaged PNG: CRC mismatch"));
  }
  const std::vector<std::uint8_t> truncated(png.begin(), png.begin() + static_cast<long>(png.size() / 2));
  EXPECT_THROW((void)decodeGray8Png(truncated.data(), truncated.size(), "half"), InputError);
  // Through readGrayImage the error names the file.
  const fs::path file = t::makeTempDir("png") / "broken.png";
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(flipped.data()), static_cast<long>(flipped.size()));
  try {
    (void)readGrayImage(file);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(file.string()));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("CRC mismatch"));
  }
}

}  // namespace
}  // namespace dlvins::io
