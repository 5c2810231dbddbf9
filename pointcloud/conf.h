#pragma once
// The Stanford `.conf` file (Stanford 3D Scanning Repository): which scans make up an object
// and where each one sits. This is the project's one reader and writer of the format. It is a
// file format like PLY, so it lives in the core beside the other readers: registration/
// (`pointfan merge --conf`) and baselines/ (`pointfan reconstruct --method open3d-tsdf`) both
// read .conf files, and baselines/ does not link registration/ (it would pull PCL's
// registration and OpenCV into a module that uses neither).

#include <Eigen/Core>

#include <filesystem>
#include <vector>

namespace pf::pointcloud {

/// One `bmesh` line: a scan file and its pose.
struct ConfScan {
  std::filesystem::path file;  ///< resolved against the .conf file's folder when read
  /// Scan frame → common frame, as a 4x4 rigid transform: p_common = pose * p_scan.
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
};

/// The scans of a .conf file, in file order.
struct Conf {
  std::vector<ConfScan> scans;
};

/// The pose of a `bmesh FILE tx ty tz qx qy qz qw` line: the quaternion is scalar-last and
/// the scan point p goes to the common frame as R(q)^T p + t (the Stanford convention; the
/// naive R(q) p + t only agrees for the identity and 180° scans). The quaternion is
/// normalised first, whatever its magnitude (1e-200 and 1e200 components alike); a zero
/// quaternion is an error the caller reports.
Eigen::Matrix4d poseFromConf(const Eigen::Vector3d& t, const Eigen::Vector4d& qxyzw);

/// The inverse of poseFromConf: the translation and the unit quaternion (x, y, z, w, with
/// w >= 0) of a rigid `pose`.
void confFromPose(const Eigen::Matrix4d& pose, Eigen::Vector3d& t, Eigen::Vector4d& qxyzw);

/// Reads a .conf file. `bmesh FILE tx ty tz qx qy qz qw` lines give scans (a relative FILE is
/// resolved against the .conf's folder, an absolute one kept; poses as poseFromConf);
/// `camera` and `mesh` lines, blank lines and `#` comments are ignored; fields are separated
/// by spaces or tabs, a trailing CR is dropped. The scan files are not opened: whoever reads
/// them reports a missing one (pointcloud::readFile: "FILE: no such file"). Throws InputError
/// "CONF:LINE: what is wrong" for a line with a missing, extra or non-finite field, a zero
/// quaternion or an unknown keyword, and "CONF: ..." for a file that cannot be opened, a
/// directory, or a file with no `bmesh` line.
Conf readConf(const std::filesystem::path& path);

/// Writes `conf` atomically as `bmesh` lines (full double precision); scan paths inside the
/// .conf folder are written relative to it.
void writeConf(const std::filesystem::path& path, const Conf& conf);

}  // namespace pf::pointcloud
