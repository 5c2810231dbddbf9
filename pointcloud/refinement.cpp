// Section 5.3 of Linsen (2001): refinement without detail information.

#include "pointcloud/refinement.h"

#include "pointcloud/local_ring.h"
#include "pointcloud/mutable_knn.h"
#include "pointcloud/reduction.h"
#include "pointcloud/smoothing.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <limits>
#include <queue>
#include <string>

namespace pf::pointcloud {

namespace {

constexpr std::size_t kCandidateFactor = 2;

struct Entry {
  double m;
  std::uint32_t id;
  std::uint32_t version;
};
// Highest M on top; among equal M the smaller index.
struct Lower {
  bool operator()(const Entry& a, const Entry& b) const {
    return a.m < b.m || (a.m == b.m && a.id > b.id);
  }
};

class Refiner {
 public:
  Refiner(const PointCloud& cloud, const RefinementOptions& opt)
      : opt_(opt), out_(cloud), useColour_(cloud.hasColors()) {}

  RefinementResult run();

 private:
  std::size_t ringSize() const { return std::min<std::size_t>(opt_.k, knn_->presentCount() - 1); }
  void computeRing(std::uint32_t i) {
    thread_local std::vector<std::uint32_t> near;
    // The plane is fitted to 2k candidates (Section 3's k'): inserted points are denser along
    // the fans they fill, and k nearest alone can be nearly collinear there.
    knn_->nearest(pos()[i], kCandidateFactor * ringSize(), i, near);
    LocalRing r = sortRing(pos(), i, near, opt_.maxAngle, ringSize());
    rings_[i] = std::move(r.ids);
    normals_[i] = r.normal;
    closed_[i] = r.closed;
    double far = 0;
    for (std::uint32_t q : rings_[i]) far = std::max(far, (pos()[q] - pos()[i]).squaredNorm());
    reach2_[i] = far;
  }
  double information(std::uint32_t i) const {
    thread_local std::vector<Eigen::Vector3d> qs, ns;
    thread_local std::vector<Eigen::Vector3f> cs;
    qs.clear(), ns.clear(), cs.clear();
    for (std::uint32_t q : rings_[i]) {
      qs.push_back(pos()[q]);
      ns.push_back(normals_[q]);
      if (useColour_) cs.push_back(out_.colors[q]);
    }
    return informationTerms(pos()[i], normals_[i], qs, ns, useColour_ ? &out_.colors[i] : nullptr,
                            useColour_ ? &cs : nullptr)
        .total(opt_.weights);
  }
  const std::vector<Eigen::Vector3d>& pos() const { return out_.positions; }
  void push(std::uint32_t i) {
    info_[i] = information(i);
    queue_.push({info_[i], i, ++version_[i]});
  }

  const RefinementOptions& opt_;
  PointCloud out_;
  const bool useColour_;
  std::unique_ptr<MutableKnn> knn_;
  std::vector<std::vector<std::uint32_t>> rings_;
  std::vector<Eigen::Vector3d> normals_;
  std::vector<char> closed_;
  std::vector<double> reach2_;  // squared distance to the farthest ring member
  std::vector<double> info_;
  std::vector<std::uint32_t> version_;
  std::vector<char> retired_;
  std::priority_queue<Entry, std::vector<Entry>, Lower> queue_;
};

RefinementResult Refiner::run() {
  RefinementResult result;
  const std::size_t n = out_.size();
  const std::size_t target = std::size_t(std::llround(opt_.factor * double(n)));
  out_.positions.reserve(target);
  knn_ = std::make_unique<MutableKnn>(out_.positions);
  rings_.resize(n), normals_.resize(n), closed_.resize(n), reach2_.resize(n);
  info_.resize(n), version_.assign(n, 0), retired_.assign(n, 0);
  for (std::uint32_t i = 0; i < n; ++i) computeRing(i);
  for (std::uint32_t i = 0; i < n; ++i) push(i);
  const bool normals = out_.hasNormals();
  const bool scanIds = out_.hasScanIds();
  reportProgress(opt_.progress, "refinement", 0.0);
  constexpr std::size_t kProgressEvery = 2048;
  // s closer than this fraction of p's ring reach to an existing point would nearly duplicate
  // it (the reach spans about two spacings, so this is a tenth of a spacing).
  constexpr double kCoincident = 0.05;
  std::vector<std::uint32_t> near, touched, stamp;
  stamp.reserve(target);
  std::uint32_t round = 0;
  while (out_.size() < target && !queue_.empty()) {
    const Entry top = queue_.top();
    queue_.pop();
    const std::uint32_t p = top.id;
    if (retired_[p] || top.version != version_[p]) continue;
    const auto& ring = rings_[p];
    if (ring.size() < 2) {
      retired_[p] = 1;
      ++result.retired;
      continue;
    }
    // q: the ring member of highest M; r: its ring predecessor or successor of higher M.
    std::size_t qi = 0;
    for (std::size_t j = 1; j < ring.size(); ++j) {
      const double a = info_[ring[j]], b = info_[ring[qi]];
      if (a > b || (a == b && ring[j] < ring[qi])) qi = j;
    }
    const std::size_t m = ring.size();
    const bool hasPrev = closed_[p] || qi > 0;
    const bool hasNext = closed_[p] || qi + 1 < m;
    const std::uint32_t prev = ring[(qi + m - 1) % m], next = ring[(qi + 1) % m];
    std::uint32_t r;
    if (hasPrev && hasNext)
      r = (info_[prev] > info_[next] || (info_[prev] == info_[next] && prev < next)) ? prev : next;
    else
      r = hasPrev ? prev : next;
    const std::uint32_t q = ring[qi];
    const double mp = info_[p], mq = info_[q], mr = info_[r];
    const double sum = mp + mq + mr;
    const Eigen::Vector3d& P = pos()[p];
    // Offsets from p keep precision far from the origin.
    Eigen::Vector3d s = sum > 0
                            ? Eigen::Vector3d(P + (mq * (pos()[q] - P) + mr * (pos()[r] - P)) / sum)
                            : Eigen::Vector3d(P + ((pos()[q] - P) + (pos()[r] - P)) / 3.0);
    // Move s along its ring's normal by the operator (Section 5.3).
    knn_->nearest(s, std::min<std::size_t>(kCandidateFactor * opt_.k, knn_->presentCount()),
                  std::numeric_limits<std::uint32_t>::max(), near);
    if (near.empty() ||
        (pos()[near[0]] - s).squaredNorm() <= kCoincident * kCoincident * reach2_[p]) {
      retired_[p] = 1;
      ++result.retired;
      continue;
    }
    {
      // The ring of s among the present points: sortRing needs s as a member of the positions.
      out_.positions.push_back(s);
      const std::uint32_t sid = std::uint32_t(out_.size() - 1);
      const LocalRing sr = sortRing(pos(), sid, near, opt_.maxAngle, std::size_t(opt_.k));
      std::vector<Eigen::Vector3d> rp;
      for (std::uint32_t x : sr.ids) rp.push_back(pos()[x]);
      const Eigen::Vector3d star = linsenPoint(s, rp, sr.closed);
      const Eigen::Vector3d move = (star - s).dot(sr.normal) * sr.normal;
      // Only where the ring of s closes: on a one-sided ring (s at the front of a region that is
      // already refined) p* extrapolates, and s stays in the triangle p q r instead.
      if (sr.closed && move.allFinite()) out_.positions[sid] = s + move;
      s = out_.positions[sid];
      out_.positions.pop_back();
    }
    knn_->nearest(s, 1, std::numeric_limits<std::uint32_t>::max(), near);
    if ((pos()[near[0]] - s).squaredNorm() <= kCoincident * kCoincident * reach2_[p]) {
      retired_[p] = 1;
      ++result.retired;
      continue;
    }
    // Attributes of the new point.
    const std::uint32_t sid = std::uint32_t(out_.size());
    out_.positions.push_back(s);
    if (useColour_) {
      const Eigen::Vector3f c =
          sum > 0 ? Eigen::Vector3f((float(mp) * out_.colors[p] + float(mq) * out_.colors[q] +
                                     float(mr) * out_.colors[r]) /
                                    float(sum))
                  : Eigen::Vector3f((out_.colors[p] + out_.colors[q] + out_.colors[r]) / 3.0f);
      out_.colors.push_back(c.cwiseMax(0.0f).cwiseMin(1.0f));  // rounding may step past 1
    }
    if (scanIds) out_.scanIds.push_back(out_.scanIds[p]);
    for (auto& f : out_.scalars) f.values.push_back(f.values[p]);
    knn_->add(sid);
    rings_.emplace_back(), normals_.emplace_back(), closed_.push_back(0), reach2_.push_back(0);
    info_.push_back(0), version_.push_back(0), retired_.push_back(0);
    computeRing(sid);
    if (normals) {
      Eigen::Vector3f nn = normals_[sid].cast<float>();
      if (nn.dot(out_.normals[p]) < 0) nn = -nn;
      out_.normals.push_back(nn);
    }
    // Points whose k nearest now include s: among the points near s, those for which s lies
    // within their ring's reach.
    constexpr std::size_t kSearchFactor = 4;
    knn_->nearest(s, kSearchFactor * std::size_t(opt_.k), sid, near);
    touched.clear();
    touched.push_back(sid);
    for (std::uint32_t x : near)
      if ((pos()[x] - s).squaredNorm() <= reach2_[x] || rings_[x].size() < std::size_t(opt_.k)) {
        computeRing(x);
        touched.push_back(x);
      }
    if (++round == 0) std::fill(stamp.begin(), stamp.end(), 0), round = 1;
    stamp.resize(out_.size(), 0);
    for (std::size_t t = 0, e = touched.size(); t < e; ++t) {
      const std::uint32_t x = touched[t];
      if (stamp[x] != round) stamp[x] = round;
      for (std::uint32_t y : rings_[x])
        if (stamp[y] != round) stamp[y] = round, touched.push_back(y);
    }
    for (std::uint32_t x : touched)
      if (!retired_[x]) push(x);
    ++result.inserted;
    if (result.inserted % kProgressEvery == 0)
      reportProgress(opt_.progress, "refinement", double(out_.size() - n) / double(target - n));
  }
  reportProgress(opt_.progress, "refinement", 1.0);
  result.cloud = std::move(out_);
  return result;
}

}  // namespace

RefinementResult refinePointCloud(const PointCloud& cloud, const RefinementOptions& options) {
  checkConsistent(cloud);
  if (cloud.size() < 3)
    throw InputError("refine: " + std::to_string(cloud.size()) +
                     " points (at least 3 are needed to insert between them)");
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!cloud.positions[i].allFinite())
      throw InputError("refine: point " + std::to_string(i) + " has a non-finite coordinate");
  if (!(options.factor >= 1 && options.factor <= 10))
    throw InputError("refine: factor " + std::to_string(options.factor) + " is not in [1, 10]");
  if (options.k < 2)
    throw InputError("refine: k = " + std::to_string(options.k) + " (must be >= 2)");
  if (double(cloud.size()) * options.factor > double(std::numeric_limits<std::uint32_t>::max() - 1))
    throw InputError("refine: the result would exceed 2^32 - 2 points");
  Refiner refiner(cloud, options);
  return refiner.run();
}

}  // namespace pf::pointcloud
