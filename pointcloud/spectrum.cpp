// Section 6.2 of Linsen (2001): filters on the detail frequency spectrum.

#include "pointcloud/spectrum.h"

#include "pointcloud/progress.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace pf::pointcloud {

namespace {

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
  auto slotOf = [&](std::uint32_t id) {
    return std::size_t(std::lower_bound(out.ids.begin(), out.ids.end(), id) - out.ids.begin());
  };
  // The largest detail the filter removes: no removed point moves farther than it.
  double largestRemoved = 0.0;
  for (std::size_t r = 0; r < h.records(); ++r)
    if (gains[r] == 0.0) largestRemoved = std::max(largestRemoved, h.details[r].norm());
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
    if (gains[r] == 1.0 && !moved) continue;  // exactly where it was
    const std::size_t s = slotOf(h.recordIds[r]);
    const float* gamma = h.gammas.data() + h.ringOffsets[r];
    const std::size_t m = ringOriginal.size();
    if (gains[r] != 0.0) {  // the paper's reinsertion: p' of the filtered ring plus F_f (gain d)
      const DetailFrame frame = detailFrame(ringFiltered);
      pos[s] = detailBasePoint(frame, ringFiltered, gamma) + frame.axes * (gains[r] * h.details[r]);
      continue;
    }
    // A removed detail: the original base point p'_o = p_o - F_o d, moved with its ring by the
    // convex weights max(gamma, 0) (normalised; uniform where none is positive), not at
    // sum gamma_i q_i of the filtered ring. The weights of the geometric operator take both
    // signs and reach |gamma| ~ 10-1000 on irregular coarse rings, so that sum multiplies every
    // displacement of the ring; a detail-less point placed on detail-less points compounded it
    // from level to level (a bumpy sphere of 60,000 points low-passed at 1 % had points 0.58
    // off the radius). A convex combination is never longer than the longest displacement.
    double positive = 0.0;
    for (std::size_t i = 0; i < m; ++i) positive += std::max(0.0, double(gamma[i]));
    Eigen::Vector3d shift = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < m; ++i) {
      const double w =
          positive > 0.0 ? std::max(0.0, double(gamma[i])) / positive : 1.0 / double(m);
      shift += w * (ringFiltered[i] - ringOriginal[i]);
    }
    Eigen::Vector3d displacement = shift - detailFrame(ringOriginal).axes * h.details[r];
    // What is left to add up: on a convex surface every removed detail points outwards, so the
    // ring's inward displacement and the point's own add (on the bumpy sphere at 1 % the
    // farthest point moved 1.07 times the largest removed detail). The displacement is limited
    // to that detail, keeping its direction: a point loses at most what the filter removes.
    const double length = displacement.norm();
    if (length > largestRemoved) displacement *= largestRemoved / length;
    pos[s] = original[s] + displacement;
  }
  return out;
}

}  // namespace pf::pointcloud
