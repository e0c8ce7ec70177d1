#include "dlvins/io/trajectory_io.h"

#include <array>

#include <Eigen/LU>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/io/text_table.h"

namespace dlvins::io {
namespace {

constexpr std::array<std::string_view, 8> kTumFields = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
constexpr std::array<std::string_view, 17> kAslFields = {
    "timestamp", "p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z", "v_x", "v_y", "v_z",
    "b_w_x", "b_w_y", "b_w_z", "b_a_x", "b_a_y", "b_a_z"};
constexpr std::array<std::string_view, 12> kKittiFields = {"r11", "r12", "r13", "tx", "r21", "r22",
                                                           "r23", "ty", "r31", "r32", "r33", "tz"};

Eigen::Quaterniond quaternion(const TextTable& t, const TextRow& row, double w, double x, double y, double z,
                              std::string_view field) {
  const Eigen::Quaterniond q(w, x, y, z);
  if (q.norm() < 1e-6) throw InputError("quaternion has (near) zero norm", t.at(row, field));
  return q.normalized();
}

Eigen::Vector3d vec3(const TextTable& t, const TextRow& row, std::size_t col, std::string_view fx,
                     std::string_view fy, std::string_view fz) {
  return {t.number(row, col, fx), t.number(row, col + 1, fy), t.number(row, col + 2, fz)};
}

void requireExactly(const TextTable& t, const TextRow& row, std::size_t n, std::string_view layout) {
  if (row.fields.size() != n)
    throw InputError(fmt::format("expected {} columns ({}), found {}", n, layout, row.fields.size()),
                     {t.file, row.line, ""});
}

Trajectory readTum(const TextTable& t, bool with_orientation) {
  Trajectory traj;
  traj.has_orientation = with_orientation;
  // TUM files may carry extra columns after qw (e.g. KAIST VIO's covariances): they are ignored,
  // but every row must have as many as the first.
  const std::size_t n = with_orientation ? std::max<std::size_t>(8, t.rows.front().fields.size()) : 4;
  const std::string_view layout = with_orientation ? "TUM: t x y z qx qy qz qw" : "t x y z";
  for (const auto& row : t.rows) {
    requireExactly(t, row, n, layout);
    traj.stamps.push_back(t.seconds(row, 0, kTumFields[0]));
    traj.stamps_s.push_back(t.number(row, 0, kTumFields[0]));  // what numpy parses
    const Eigen::Vector3d p = vec3(t, row, 1, kTumFields[1], kTumFields[2], kTumFields[3]);
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (with_orientation) {
      const double qx = t.number(row, 4, kTumFields[4]), qy = t.number(row, 5, kTumFields[5]);
      const double qz = t.number(row, 6, kTumFields[6]), qw = t.number(row, 7, kTumFields[7]);
      q = quaternion(t, row, qw, qx, qy, qz, "qw");
    }
    traj.poses.emplace_back(q, p);
  }
  return traj;
}

Trajectory readAsl(const TextTable& t) {
  Trajectory traj;
  const bool full = !t.rows.empty() && t.rows.front().fields.size() >= 17;
  if (full) traj.states.emplace();
  for (const auto& row : t.rows) {
    t.requireColumns(row, full ? 17 : 8, full ? "ASL: t[ns], p, q_wxyz, v, b_w, b_a" : "ASL: t[ns], p, q_wxyz");
    traj.stamps.push_back(t.nanoseconds(row, 0, kAslFields[0]));
    const Eigen::Vector3d p = vec3(t, row, 1, kAslFields[1], kAslFields[2], kAslFields[3]);
    const double qw = t.number(row, 4, kAslFields[4]), qx = t.number(row, 5, kAslFields[5]);
    const double qy = t.number(row, 6, kAslFields[6]), qz = t.number(row, 7, kAslFields[7]);
    traj.poses.emplace_back(quaternion(t, row, qw, qx, qy, qz, "q_w"), p);
    if (full) {
      traj.states->velocity.push_back(vec3(t, row, 8, kAslFields[8], kAslFields[9], kAslFields[10]));
      traj.states->gyro_bias.push_back(vec3(t, row, 11, kAslFields[11], kAslFields[12], kAslFields[13]));
      traj.states->accel_bias.push_back(vec3(t, row, 14, kAslFields[14], kAslFields[15], kAslFields[16]));
    }
  }
  return traj;
}

Trajectory readKitti(const TextTable& t) {
  Trajectory traj;
  traj.index_stamps = true;
  Timestamp index = 0;
  for (const auto& row : t.rows) {
    requireExactly(t, row, 12, "KITTI: 12 values of a row-major 3x4 pose");
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T(r, c) = t.number(row, static_cast<std::size_t>(4 * r + c), kKittiFields[4 * r + c]);
    const double det = T.topLeftCorner<3, 3>().determinant();
    if (!(det > 0.5 && det < 1.5))
      throw InputError(fmt::format("rotation block is not a rotation (determinant {:.6g})", det), t.at(row, "r11"));
    traj.stamps.push_back(index++);
    traj.poses.push_back(SE3::fromMatrix(T));
    traj.raw_rotations.emplace_back(T.topLeftCorner<3, 3>());
  }
  return traj;
}

}  // namespace

TrajectoryFormat parseTrajectoryFormat(std::string_view name) {
  if (name == "auto") return TrajectoryFormat::Auto;
  if (name == "tum") return TrajectoryFormat::Tum;
  if (name == "txyz") return TrajectoryFormat::TumXyz;
  if (name == "asl" || name == "euroc") return TrajectoryFormat::Asl;
  if (name == "kitti") return TrajectoryFormat::Kitti;
  throw InputError(fmt::format("unknown trajectory format '{}' (known: auto, tum, txyz, asl, euroc, kitti)", name),
                   {"", 0, "--format"});
}

std::string_view formatName(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::Auto: return "auto";
    case TrajectoryFormat::Tum: return "tum";
    case TrajectoryFormat::TumXyz: return "txyz";
    case TrajectoryFormat::Asl: return "asl";
    case TrajectoryFormat::Kitti: return "kitti";
  }
  return "?";
}

std::vector<std::string> trajectoryFormatNames() { return {"auto", "tum", "txyz", "asl", "kitti"}; }

TrajectoryFormat detectTrajectoryFormat(const std::filesystem::path& path) {
  const TextRow comma_row = firstDataRow(path, Delimiter::Comma);
  if (comma_row.line == 0) throw InputError("file holds no poses (only comments or blank lines)", {path.string(), 0, ""});
  if (comma_row.fields.size() > 1) return TrajectoryFormat::Asl;
  const TextRow row = firstDataRow(path, Delimiter::Whitespace);
  switch (row.fields.size()) {
    case 8: return TrajectoryFormat::Tum;
    case 12: return TrajectoryFormat::Kitti;
    case 4: return TrajectoryFormat::TumXyz;
    default:
      if (row.fields.size() > 8) return TrajectoryFormat::Tum;  // TUM with extra columns
      throw InputError(fmt::format("cannot detect the trajectory format from {} columns (TUM has 8 or more, KITTI "
                                   "12, t x y z 4, ASL is comma-separated); pass --format",
                                   row.fields.size()),
                       {path.string(), row.line, ""});
  }
}

Trajectory readTrajectory(const std::filesystem::path& path, TrajectoryFormat format) {
  return readTrajectory(path, TrajectoryReadOptions{format, false, ""});
}

Trajectory readTrajectory(const std::filesystem::path& path, const TrajectoryReadOptions& options) {
  TrajectoryFormat format = options.format;
  if (format == TrajectoryFormat::Auto) format = detectTrajectoryFormat(path);
  const TextTable table =
      readTextTable(path, format == TrajectoryFormat::Asl ? Delimiter::Comma : Delimiter::Whitespace);
  if (table.rows.empty()) throw InputError("file holds no poses", {path.string(), 0, ""});
  Trajectory traj;
  switch (format) {
    case TrajectoryFormat::Tum: traj = readTum(table, true); break;
    case TrajectoryFormat::TumXyz: traj = readTum(table, false); break;
    case TrajectoryFormat::Asl: traj = readAsl(table); break;
    case TrajectoryFormat::Kitti: traj = readKitti(table); break;
    case TrajectoryFormat::Auto: break;
  }
  requireIncreasing(table, traj.stamps, "timestamp", options.allow_duplicate_stamps, options.duplicate_hint);
  traj.source = path.string();
  traj.lines.reserve(table.rows.size());
  for (const auto& row : table.rows) traj.lines.push_back(row.line);
  return traj;
}

std::string tumLine(Timestamp t, const SE3& T) {
  const auto& p = T.translation();
  const auto& q = T.quaternion();
  return fmt::format("{} {} {} {} {} {} {} {}\n", formatSeconds(t), p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
}

void writeTrajectory(const Trajectory& traj, const std::filesystem::path& path, TrajectoryFormat format) {
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  if (format == TrajectoryFormat::Auto) format = TrajectoryFormat::Tum;
  if (format == TrajectoryFormat::Tum) fmt::format_to(it, "# timestamp tx ty tz qx qy qz qw\n");
  if (format == TrajectoryFormat::TumXyz) fmt::format_to(it, "# timestamp tx ty tz\n");
  if (format == TrajectoryFormat::Asl) {
    fmt::format_to(it, "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []");
    if (traj.states)
      fmt::format_to(it, ",v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],b_w_RS_S_x [rad s^-1],"
                         "b_w_RS_S_y [rad s^-1],b_w_RS_S_z [rad s^-1],b_a_RS_S_x [m s^-2],b_a_RS_S_y [m s^-2],"
                         "b_a_RS_S_z [m s^-2]");
    fmt::format_to(it, "\n");
  }
  for (std::size_t i = 0; i < traj.size(); ++i) {
    const auto& T = traj.poses[i];
    const auto& p = T.translation();
    const auto& q = T.quaternion();
    switch (format) {
      case TrajectoryFormat::Tum: fmt::format_to(it, "{}", tumLine(traj.stamps[i], T)); break;
      case TrajectoryFormat::TumXyz:
        fmt::format_to(it, "{} {} {} {}\n", formatSeconds(traj.stamps[i]), p.x(), p.y(), p.z());
        break;
      case TrajectoryFormat::Asl:
        fmt::format_to(it, "{},{},{},{},{},{},{},{}", traj.stamps[i], p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
        if (traj.states) {
          for (const auto* v : {&traj.states->velocity[i], &traj.states->gyro_bias[i], &traj.states->accel_bias[i]})
            fmt::format_to(it, ",{},{},{}", v->x(), v->y(), v->z());
        }
        fmt::format_to(it, "\n");
        break;
      case TrajectoryFormat::Kitti: {
        const Eigen::Matrix4d M = T.matrix();
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c) fmt::format_to(it, "{}{}", M(r, c), (r == 2 && c == 3) ? "\n" : " ");
        break;
      }
      case TrajectoryFormat::Auto: break;
    }
  }
  writeFileAtomically(path, std::string_view(out.data(), out.size()));
}

}  // namespace dlvins::io
