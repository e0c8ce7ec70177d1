// dlvins info BAG, dlvins convert: bags without ROS.
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/io/bag/bag_convert.h"
#include "dlvins/io/bag/bag_reader.h"
#include "dlvins/pipeline/runner.h"

namespace dlvins::app {
namespace {

struct InfoArgs {
  std::string bag;
  bool json = false;
};

void runInfo(const InfoArgs& a) {
  const auto bag = io::bag::openBag(a.bag);
  const io::bag::BagSummary s = io::bag::summarizeBag(*bag);
  if (!a.json) {
    fmt::print("{}", io::bag::formatBagSummary(s));
    return;
  }
  nlohmann::json j = {{"path", s.path},         {"storage", s.storage},   {"start_ns", s.start_ns},
                      {"end_ns", s.end_ns},     {"duration_s", toSeconds(s.end_ns - s.start_ns)},
                      {"messages", s.messages}, {"topics", nlohmann::json::array()}};
  for (const auto& t : s.topics)
    j["topics"].push_back({{"name", t.name},
                           {"type", t.type},
                           {"messages", t.messages},
                           {"rate_hz", t.rate_hz},
                           {"first_ns", t.first_ns},
                           {"last_ns", t.last_ns}});
  fmt::print("{}\n", j.dump(2));
}

struct ConvertArgs {
  std::string in, out, to = "auto", compression = "none", images = "raw";
  std::string dataset_config = "euroc", configs_dir;
  std::vector<std::string> assignments;
};

void runConvert(const ConvertArgs& a) {
  pipeline::RunOptions options;
  pipeline::composeRunOptions(options, configsDir(a.configs_dir), a.dataset_config, {}, a.assignments);
  const bool in_is_bag = io::bag::looksLikeRosbag1(a.in) || io::bag::looksLikeRosbag2(a.in);
  std::string to = a.to;
  if (to == "auto") to = in_is_bag ? "euroc" : "rosbag1";
  io::bag::ConvertStats stats;
  if (to == "euroc") {
    if (!in_is_bag) throw InputError("not a bag (a .bag file, a rosbag2 folder, a .db3 or .mcap file)", {a.in, 0, "--in"});
    const auto bag = io::bag::openBag(a.in);
    stats = io::bag::bagToEuroc(*bag, options.reader, a.out);
  } else {
    const std::map<std::string, std::string> storages = {{"rosbag1", "rosbag1"},
                                                         {"rosbag2", "rosbag2/mcap"},
                                                         {"mcap", "rosbag2/mcap"},
                                                         {"sqlite3", "rosbag2/sqlite3"}};
    const auto it = storages.find(to);
    if (it == storages.end())
      throw InputError(fmt::format("unknown target '{}' (euroc, rosbag1, rosbag2 = mcap, sqlite3)", to), {"", 0, "--to"});
    io::bag::EurocToBagOptions o;
    o.writer.storage = it->second;
    o.writer.compression = a.compression;
    o.images = a.images;
    stats = io::bag::eurocToBag(a.in, options.reader, a.out, o);
  }
  fmt::print("wrote {}: {} images, {} IMU samples{}\n", a.out, stats.images, stats.imu,
             stats.skipped ? fmt::format(" ({} messages with stamps not increasing skipped)", stats.skipped) : "");
}

}  // namespace

void registerBag(CLI::App& app) {
  auto info = std::make_shared<InfoArgs>();
  CLI::App* i = app.add_subcommand("info", "topics, types, message counts, rates and time span of a ROS 1 or ROS 2 bag");
  i->add_option("bag", info->bag, "a .bag file, a rosbag2 folder (metadata.yaml), or a .db3 / .mcap file")->required();
  i->add_flag("--json", info->json, "print JSON instead of a table");
  i->callback([info] { runInfo(*info); });

  auto conv = std::make_shared<ConvertArgs>();
  CLI::App* c = app.add_subcommand(
      "convert",
      "a bag (ROS 1 or ROS 2) to an EuRoC/ASL folder, or an EuRoC folder to a bag (ROS 1, or rosbag2 MCAP / sqlite3); "
      "topics, stamps and calibration from the dataset config (reader.topics.*, reader.stamp, reader.calibration)");
  c->add_option("--in", conv->in, "a bag, or an EuRoC/ASL folder")->required();
  c->add_option("--out", conv->out, "the folder (or .bag file / rosbag2 folder) to create; must not exist or be empty")
      ->required();
  c->add_option("--to", conv->to, "euroc, rosbag1, rosbag2 (= mcap), mcap, sqlite3; auto: euroc from a bag, rosbag1 from a folder")
      ->capture_default_str();
  c->add_option("--compression", conv->compression, "bag chunks: none, lz4, bz2 (rosbag1), zstd (mcap)")->capture_default_str();
  c->add_option("--images", conv->images, "into a bag: raw (sensor_msgs/Image mono8) or png (CompressedImage, the files' bytes)")
      ->capture_default_str();
  c->add_option("--dataset-config", conv->dataset_config, "configs/datasets/<name>.yaml (topics, stamps, calibration)")
      ->capture_default_str();
  c->add_option("--set", conv->assignments, "key=value, e.g. reader.topics.cam0=/left/image_raw (repeatable)");
  c->add_option("--configs-dir", conv->configs_dir, "where configs/ lives (default: the source tree's)");
  c->callback([conv] { runConvert(*conv); });
}

}  // namespace dlvins::app
