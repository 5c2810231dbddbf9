#include "pointcloud/conf.h"

#include "pointcloud/atomic_file.h"
#include "pointcloud/progress.h"

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>

namespace pf::pointcloud {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void lineError(const fs::path& path, int line, const std::string& what) {
  throw InputError(path.string() + ":" + std::to_string(line) + ": " + what);
}

double parseNumber(const fs::path& path, int line, const std::string& field,
                   const std::string& token) {
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(token, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != token.size() || !std::isfinite(value))
    lineError(path, line, "bmesh " + field + " is not a finite number: '" + token + "'");
  return value;
}

}  // namespace

Eigen::Matrix4d poseFromConf(const Eigen::Vector3d& t, const Eigen::Vector4d& qxyzw) {
  // Scaled by its largest component first: the norm of a quaternion written with huge
  // components (1e200) overflows, and normalising by infinity would give the zero rotation.
  const double scale = qxyzw.cwiseAbs().maxCoeff();
  const Eigen::Vector4d u = scale > 0 ? Eigen::Vector4d(qxyzw / scale) : qxyzw;
  Eigen::Quaterniond q(u[3], u[0], u[1], u[2]);
  q.normalize();
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = q.toRotationMatrix().transpose();
  pose.topRightCorner<3, 1>() = t;
  return pose;
}

void confFromPose(const Eigen::Matrix4d& pose, Eigen::Vector3d& t, Eigen::Vector4d& qxyzw) {
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>().transpose();
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  t = pose.topRightCorner<3, 1>();
  qxyzw = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
}

Conf readConf(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw InputError(path.string() + ": is a directory, not a .conf file");
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open the .conf file");
  const fs::path folder = path.parent_path();
  Conf conf;
  std::string text;
  int line = 0;
  static const char* const kFieldNames[] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  while (std::getline(in, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    std::istringstream tokens(text);
    std::string keyword;
    if (!(tokens >> keyword) || keyword[0] == '#') continue;
    if (keyword == "camera" || keyword == "mesh") continue;
    if (keyword != "bmesh")
      lineError(path, line, "unknown keyword '" + keyword + "' (expected bmesh, camera or mesh)");
    std::string file;
    if (!(tokens >> file)) lineError(path, line, "bmesh needs a file name");
    double values[7];
    for (int i = 0; i < 7; ++i) {
      std::string token;
      if (!(tokens >> token))
        lineError(path, line, std::string("bmesh ") + file + ": missing " + kFieldNames[i]);
      values[i] = parseNumber(path, line, kFieldNames[i], token);
    }
    std::string extra;
    if (tokens >> extra) lineError(path, line, "unexpected '" + extra + "' after qw");
    const Eigen::Vector4d q(values[3], values[4], values[5], values[6]);
    if (!(q.cwiseAbs().maxCoeff() > 0))
      lineError(path, line, "bmesh " + file + ": zero quaternion");
    ConfScan scan;
    scan.file = fs::path(file).is_absolute() ? fs::path(file) : folder / file;
    scan.pose = poseFromConf(Eigen::Vector3d(values[0], values[1], values[2]), q);
    conf.scans.push_back(std::move(scan));
  }
  if (conf.scans.empty()) throw InputError(path.string() + ": no bmesh line (no scans)");
  return conf;
}

void writeConf(const fs::path& path, const Conf& conf) {
  std::ostringstream text;
  text << std::setprecision(17);
  const fs::path folder = fs::absolute(path).parent_path();
  for (const ConfScan& scan : conf.scans) {
    Eigen::Vector3d t;
    Eigen::Vector4d q;
    confFromPose(scan.pose, t, q);
    fs::path file = scan.file;
    const fs::path absolute = fs::absolute(file).lexically_normal();
    const fs::path relative = absolute.lexically_relative(folder);
    if (!relative.empty() && *relative.begin() != "..") file = relative;
    text << "bmesh " << file.string() << ' ' << t[0] << ' ' << t[1] << ' ' << t[2] << ' ' << q[0]
         << ' ' << q[1] << ' ' << q[2] << ' ' << q[3] << '\n';
  }
  writeTextFileAtomically(path, text.str());
}

}  // namespace pf::pointcloud
