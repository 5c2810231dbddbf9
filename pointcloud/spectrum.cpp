// Section 6.2 of Linsen (2001): filters on the detail frequency spectrum.

#include "pointcloud/spectrum.h"

#include "pointcloud/progress.h"

#include <cmath>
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
  const MultiresolutionHierarchy filtered = filterSpectrum(h, f);
  return reinsert(filtered, filtered.coarse.size() + filtered.records());
}

}  // namespace pf::pointcloud
