// Section 6.2 of Linsen (2001): filters on the detail frequency spectrum.

#include "pointcloud/spectrum.h"

#include "pointcloud/normal_fairing.h"
#include "pointcloud/progress.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace pf::pointcloud {

namespace {

// Conjugate-gradient iterations of the fairing of a run of removed details per ratio of the
// points present to the points fixed, and at most. One iteration per unit of that ratio, the
// diffusion time (H/h)^2 of kinks at the coarse spacing H on points h apart: measured on the
// bumpy sphere of spectrum_test at 1 %, it takes the roughness to the converged value (0.00012,
// the input's 0.00024) while the smooth surface through the points kept, which the reduction
// chose among the bumps' extremes (their mean radius is 0.0016 above the input's), is not yet
// reached: 1.5 iterations per unit grew the radial spread above the input's, 2.5 the mean
// radius by 0.0009. Capped so that a low pass to 0.1 % of 10^6 points stays a few seconds.
constexpr double kFairingIterationsPerRatio = 1.0;
constexpr double kMaxFairingIterations = 200;

// detailFrame(ring) without its axes: the origin, computed as detailFrame computes it, which
// is all detailBasePoint reads.
DetailFrame ringCentroid(const std::vector<Eigen::Vector3d>& ring) {
  DetailFrame f;
  if (ring.empty()) return f;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& q : ring) origin += q - ring[0];
  f.origin = ring[0] + origin / double(ring.size());
  return f;
}

void checkLevel(double level, const char* name) {
  if (!(level >= 0 && level <= 1))
    throw InputError(std::string("spectrum filter: level ") + name + " = " + std::to_string(level) +
                     " must be in [0, 1]");
}

}  // namespace

SpectrumFilter lowPassFilter(double level) {
  SpectrumFilter f;
  f.kind = SpectrumFilterKind::LowPass;
  f.to = level;
  return f;
}

SpectrumFilter stopBandFilter(double from, double to) {
  SpectrumFilter f;
  f.kind = SpectrumFilterKind::StopBand;
  f.from = from;
  f.to = to;
  return f;
}

SpectrumFilter enhanceFilter(double factor, double from, double to) {
  SpectrumFilter f;
  f.kind = SpectrumFilterKind::Enhance;
  f.factor = factor;
  f.from = from;
  f.to = to;
  return f;
}

std::size_t recordLevelPoints(const MultiresolutionHierarchy& h, std::size_t r) {
  return h.coarse.size() + h.records() - r;
}

std::vector<double> spectrumGains(const MultiresolutionHierarchy& h, const SpectrumFilter& f) {
  checkLevel(f.to, "to");
  if (f.kind != SpectrumFilterKind::LowPass) {
    checkLevel(f.from, "from");
    if (f.kind == SpectrumFilterKind::StopBand ? !(f.from < f.to) : !(f.from <= f.to))
      throw InputError("spectrum filter: band " + std::to_string(f.from) + ":" +
                       std::to_string(f.to) + " is empty (from must be below to)");
  }
  if (f.kind == SpectrumFilterKind::Enhance && !std::isfinite(f.factor))
    throw InputError("spectrum filter: enhancement factor " + std::to_string(f.factor) +
                     " is not finite");
  // A band (from, to] in point counts; levelPoints clamps to the hierarchy's levels. The low
  // pass zeroes (to, 1]: everything finer than the level `to`.
  const double from = f.kind == SpectrumFilterKind::LowPass ? f.to : f.from;
  const double to = f.kind == SpectrumFilterKind::LowPass ? 1.0 : f.to;
  // With from = 0 the band starts below the coarse level, so that it holds every record.
  const std::size_t lo = from <= 0 ? 0 : levelPoints(h, from);
  const std::size_t hi = levelPoints(h, to);
  const double gain = f.kind == SpectrumFilterKind::Enhance ? f.factor : 0.0;
  std::vector<double> gains(h.records(), 1.0);
  for (std::size_t r = 0; r < h.records(); ++r) {
    const std::size_t points = recordLevelPoints(h, r);
    if (points > lo && points <= hi) gains[r] = gain;
  }
  return gains;
}

MultiresolutionHierarchy filterSpectrum(const MultiresolutionHierarchy& h,
                                        const SpectrumFilter& f) {
  const std::vector<double> gains = spectrumGains(h, f);
  MultiresolutionHierarchy out = h;
  for (std::size_t r = 0; r < out.records(); ++r) out.details[r] *= gains[r];
  return out;
}

LevelCloud filteredCloud(const MultiresolutionHierarchy& h, const SpectrumFilter& f) {
  const std::vector<double> gains = spectrumGains(h, f);
  // The original positions first: every record with its own detail.
  LevelCloud out = reinsert(h, h.coarse.size() + h.records());
  const std::vector<Eigen::Vector3d> original = out.cloud.positions;
  std::vector<Eigen::Vector3d>& pos = out.cloud.positions;  // filtered, in reinsertion order
  // Ids ascend without repeats, so when the last is size - 1 (every point of the original is
  // present, the usual case) a point's slot is its id: no search (the binary searches of the
  // rings' members took about a quarter of the CPU time of a low pass at 10^6 points).
  const bool slotIsId = !out.ids.empty() && std::size_t(out.ids.back()) + 1 == out.ids.size();
  auto slotOf = [&](std::uint32_t id) {
    if (slotIsId) return std::size_t(id);
    return std::size_t(std::lower_bound(out.ids.begin(), out.ids.end(), id) - out.ids.begin());
  };
  // The largest detail the filter removes: no removed point moves farther than it.
  double largestRemoved = 0.0;
  for (std::size_t r = 0; r < h.records(); ++r)
    if (gains[r] == 0.0) largestRemoved = std::max(largestRemoved, h.details[r].norm());
  auto limit = [&](std::size_t s, Eigen::Vector3d displacement) {
    const double length = displacement.norm();
    if (length > largestRemoved) displacement *= largestRemoved / length;
    pos[s] = original[s] + displacement;
  };
  // Why the fairing: a point reinserted without its detail lies on the chords (the facets) of
  // its ring, and the ring's members, when detail-less too, on those of theirs: a run of
  // removed details rebuilds a piecewise planar surface over the points kept, kinked along the
  // facets' edges at the scale of the coarser level. On the bumpy sphere at 1 % the plane-fit
  // roughness at 8 neighbours grew from the input's 0.00024 to 0.00067 (to 0.00046 with the
  // detail-less points moved half way onto their ring members' tangent planes, Phong
  // tessellation). Once a run is reinserted, its points are therefore faired along their
  // normals with every other point present fixed (normal_fairing.h: the thin-plate minimiser
  // between the fixed points reproduces quadrics, so it neither shrinks nor slides), and the
  // displacement limit is applied after (roughness 0.00012 at 1 %, 0.00021 at 10 %). Points
  // with a gain other than 0 are never moved by it.
  auto fairRun = [&](std::size_t first) {
    std::vector<std::size_t> slots;  // the points present once record `first` is reinserted
    slots.reserve(h.coarse.size() + h.records() - first);
    for (std::uint32_t id : h.coarseIds) slots.push_back(slotOf(id));
    std::vector<std::uint8_t> movable(slots.size(), 0);
    std::size_t fixed = slots.size();
    for (std::size_t q = first; q < h.records(); ++q) {
      slots.push_back(slotOf(h.recordIds[q]));
      movable.push_back(gains[q] == 0.0 ? 1 : 0);
      fixed += gains[q] == 0.0 ? 0 : 1;
    }
    std::vector<Eigen::Vector3d> p(slots.size());
    for (std::size_t x = 0; x < slots.size(); ++x) p[x] = pos[slots[x]];
    // The thin-plate problem between fixed points H apart on points h apart has a condition of
    // ~ (H/h)^4, so conjugate gradients resolve the wavelengths up to H in ~ (H/h)^2 iterations,
    // the ratio of the points present to the points fixed. Stopping there removes the kinks
    // and leaves the longer wavelengths to the chords between the points kept.
    NormalFairingOptions o;
    const double ratio = double(slots.size()) / double(std::max<std::size_t>(fixed, 1));
    o.maxIterations =
        int(std::min(kMaxFairingIterations, std::ceil(kFairingIterationsPerRatio * ratio)));
    fairAlongNormals(p, movable, o);
    for (std::size_t x = 0; x < slots.size(); ++x)
      if (movable[x]) limit(slots[x], p[x] - original[slots[x]]);
  };
  std::vector<Eigen::Vector3d> ringOriginal, ringFiltered;
  for (std::size_t step = 0; step < h.records(); ++step) {
    const std::size_t r = h.records() - 1 - step;
    ringOriginal.clear();
    ringFiltered.clear();
    bool moved = false;
    for (std::uint64_t j = h.ringOffsets[r]; j < h.ringOffsets[r + 1]; ++j) {
      const std::size_t s = slotOf(h.ringIds[j]);
      ringOriginal.push_back(original[s]);
      ringFiltered.push_back(pos[s]);
      moved = moved || pos[s] != original[s];
    }
    const std::size_t s = slotOf(h.recordIds[r]);
    const float* gamma = h.gammas.data() + h.ringOffsets[r];
    const std::size_t m = ringOriginal.size();
    if (gains[r] != 0.0) {
      // The paper's reinsertion: p' of the filtered ring plus F_f (gain d); a record whose gain
      // is 1 and whose ring did not move stays exactly where it was.
      if (gains[r] != 1.0 || moved) {
        const DetailFrame frame = detailFrame(ringFiltered);
        pos[s] =
            detailBasePoint(frame, ringFiltered, gamma) + frame.axes * (gains[r] * h.details[r]);
      }
    } else {
      // A removed detail: the original base point p'_o = p_o - F_o d, moved with its ring by the
      // convex weights max(gamma, 0) (normalised; uniform where none is positive), not at
      // sum gamma_i q_i of the filtered ring. The weights of the geometric operator take both
      // signs and reach |gamma| ~ 10-1000 on irregular coarse rings, so that sum multiplies
      // every displacement of the ring; a detail-less point placed on detail-less points
      // compounded it from level to level (a bumpy sphere of 60,000 points low-passed at 1 % had
      // points 0.58 off the radius). A convex combination is never longer than the longest
      // displacement.
      double positive = 0.0;
      for (std::size_t i = 0; i < m; ++i) positive += std::max(0.0, double(gamma[i]));
      Eigen::Vector3d shift = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < m; ++i) {
        const double w =
            positive > 0.0 ? std::max(0.0, double(gamma[i])) / positive : 1.0 / double(m);
        shift += w * (ringFiltered[i] - ringOriginal[i]);
      }
      // What is left to add up: on a convex surface every removed detail points outwards, so
      // the ring's inward displacement and the point's own add (on the bumpy sphere at 1 % the
      // farthest point moved 1.07 times the largest removed detail). The displacement is
      // limited to that detail, keeping its direction: a point loses at most what the filter
      // removes.
      // (F_o d = p_o - p'_o with p'_o as reinsert() computed it: no eigen solve for F_o.)
      limit(s, shift + (detailBasePoint(ringCentroid(ringOriginal), ringOriginal, gamma) -
                        original[s]));
    }
    // The last record of a run of removed details (in reinsertion order): fair the run.
    if (gains[r] == 0.0 && (r == 0 || gains[r - 1] != 0.0)) fairRun(r);
  }
  return out;
}

}  // namespace pf::pointcloud
