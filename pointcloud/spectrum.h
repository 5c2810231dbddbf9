#pragma once
// Section 6.2 of Linsen (2001): the detail frequency spectrum. The order in which reduction
// deleted the points is read as frequency: the first points deleted carry the details of the
// smallest neighbourhoods (high frequencies), the last ones the coarse shape (low frequencies).
// Filters scale the detail vectors of a MultiresolutionHierarchy by frequency band, and the
// filtered cloud is rebuilt by reinsertion (Section 5.2).
//
// Bands are given as levels: a level is a fraction of the original points (coarse = small).
// Record r (deletion order, r = 0 deleted first) is reinserted as the
// (coarse + records - r)-th point, so it belongs to every level of at least that many points;
// the band (from, to] holds the records whose point count lies in
// (levelPoints(from), levelPoints(to)].

#include "pointcloud/hierarchy.h"

#include <cstddef>
#include <vector>

namespace pf::pointcloud {

/// The filters of Section 6.2.
enum class SpectrumFilterKind {
  LowPass,   ///< details of the levels finer than `to` set to zero (band (to, 1])
  StopBand,  ///< details of the band (from, to] set to zero
  Enhance,   ///< details of the band (from, to] multiplied by `factor` (all by default)
};

/// One detail-spectrum filter.
struct SpectrumFilter {
  SpectrumFilterKind kind = SpectrumFilterKind::LowPass;
  double from = 0;    ///< StopBand, Enhance: lower level of the band, fraction in [0, 1]
  double to = 1;      ///< LowPass: the last level kept; StopBand, Enhance: upper level, [0, 1]
  double factor = 1;  ///< Enhance: gain of the details (finite; 1 = unchanged)
};

/// A low-pass filter keeping the details up to `level` (fraction of the points).
SpectrumFilter lowPassFilter(double level);
/// A stop-band filter removing the details of the levels (from, to].
SpectrumFilter stopBandFilter(double from, double to);
/// Enhancement: every detail (or those of the band (from, to]) multiplied by `factor`.
SpectrumFilter enhanceFilter(double factor, double from = 0, double to = 1);

/// Number of points present once record `r` is reinserted: coarse + records - r.
std::size_t recordLevelPoints(const MultiresolutionHierarchy& hierarchy, std::size_t r);

/// The gain of every record (deletion order) under `filter`. Throws InputError for levels
/// outside [0, 1], from > to (from >= to for a stop band), or a factor that is not finite.
std::vector<double> spectrumGains(const MultiresolutionHierarchy& hierarchy,
                                  const SpectrumFilter& filter);

/// The hierarchy with every detail vector multiplied by its gain (spectrumGains); rings,
/// weights and attributes unchanged.
MultiresolutionHierarchy filterSpectrum(const MultiresolutionHierarchy& hierarchy,
                                        const SpectrumFilter& filter);

/// The filtered cloud (Linsen 2001, Section 6.2, Figure 13): every record reinserted with its
/// detail multiplied by its gain (spectrumGains), last-deleted first. Points in original order
/// (ids 0 .. totalPoints - 1), with every attribute.
///
/// Stable reinsertion (spectrum.cpp): a record whose detail the filter removes (gain 0) is
/// placed at its original base point p'_o = p_o - F_o d, moved with its ring by the convex
/// combination (weights max(gamma_i, 0), normalised) of the ring members' displacements, not at
/// sum gamma_i q_i of the filtered ring, whose weights of both signs amplify those displacements
/// level after level. Such points lie on the chords of their rings, so a run of removed details
/// forms facets kinked at the scale of the coarser level: once the run is reinserted, its points
/// are faired along their normals (fairAlongNormals, normal_fairing.h) with every other point
/// present fixed, for ~ (coarser spacing / finer spacing)^2 iterations. Every removed point's
/// displacement from p_o is then limited to the largest detail the filter removes. Records with
/// a gain other than 0 are reinserted as the paper does (p' of the filtered ring plus
/// F_f (gain d)) and never faired; a record whose gain is 1 and whose ring did not move stays
/// exactly at its original position. Tested on a bumpy sphere at 1, 2, 5 and 10 % (no point
/// farther than the largest removed detail, roughness and radial spread below the input's),
/// a bumpy torus and a plane.
LevelCloud filteredCloud(const MultiresolutionHierarchy& hierarchy, const SpectrumFilter& filter);

}  // namespace pf::pointcloud
