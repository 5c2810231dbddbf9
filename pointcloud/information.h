#pragma once
// Section 5.1 of Linsen (2001): the information content M of a point, from its neighbours'
// positions, normals and colours. Reduction deletes the point of least M first; refinement
// inserts next to the point of highest M.

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace pf::pointcloud {

/// The weights alpha of M = a_d M_d + a_p M_p + a_c M_c + a_u M_u + a_colour M_colour
/// (dimensionless, >= 0). Every term has the unit length^2, so no normalisation is needed to
/// combine them: M is invariant under Euclidean motions and scales by s^2 under a uniform
/// scaling by s, for every point alike, so the deletion order is scale-invariant (the paper's
/// claim, pinned by InformationTerms.ScaleUniformlyAndIgnoreRigidMotions).
struct InformationWeights {
  double d = 1.0;       ///< distance term M_d
  double p = 1.0;       ///< non-planarity M_p
  double c = 1.0;       ///< change of the normals M_c
  double u = 1.0;       ///< non-uniformity of that change M_u
  double colour = 1.0;  ///< colour term M_colour (only where the cloud has colours)
};

/// Parses "d=1,p=1,c=1,u=1,colour=1" (any subset, any order; keys not given are 0 when at least
/// one key is given, so "d=1" means M_d alone). Also accepts "color". Throws InputError naming
/// the text and the offending key or value (unknown key, not a number, negative, all zero).
InformationWeights parseInformationWeights(const std::string& text);

/// The five terms of one point (Linsen 2001, Section 5.1), each in length^2.
struct InformationTerms {
  double d = 0;  ///< M_d = sum_j |d_j|^2, d_j = p_j - p
  double p = 0;  ///< M_p = sum_j (n . d_j)^2: distances of the neighbours from the tangent plane
  double c = 0;  ///< M_c = sum_j |n - n_j|^2 * dbar, dbar = M_d / k
  double u = 0;  ///< M_u = sum_j ((n + n_j) . d_j)^2
  double colour = 0;  ///< M_colour = sum_j |c - c_j|^2 * dbar (colours in [0, 1])

  /// The weighted sum M.
  double total(const InformationWeights& w) const {
    return w.d * d + w.p * p + w.c * c + w.u * u + w.colour * colour;
  }
};

/// The information-content terms of point `p` with unit normal `n` and its neighbours
/// `neighbours` (positions) with unit normals `neighbourNormals` (same size). `colour` and
/// `neighbourColours` may be null (then M_colour = 0); otherwise neighbourColours has one entry
/// per neighbour. The normals are plane normals whose sign is arbitrary, so each n_j is first
/// flipped to the side of n (n_j <- sign(n . n_j) n_j): M_c and M_u then do not depend on how
/// the normals happen to be oriented, which keeps M a function of the geometry alone. No
/// neighbours: every term is 0.
InformationTerms informationTerms(const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                  const std::vector<Eigen::Vector3d>& neighbours,
                                  const std::vector<Eigen::Vector3d>& neighbourNormals,
                                  const Eigen::Vector3f* colour = nullptr,
                                  const std::vector<Eigen::Vector3f>* neighbourColours = nullptr);

/// informationTerms over neighbours given by index: `ids` (size() and operator[]) into
/// `positions` and `normals` (and `colours` when `colour` is given). informationTerms is this
/// over all of its vectors; the reduction calls it with a ring's ids, which recomputes M a
/// dozen times per deletion and had copied the ring's positions and normals into vectors.
/// `normals` is anything whose operator[] gives a point's normal (the reduction's batches pass
/// the normals a member has computed over the current ones).
template <typename Ids, typename Normals = std::vector<Eigen::Vector3d>>
InformationTerms informationTermsOf(const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                    const Ids& ids, const std::vector<Eigen::Vector3d>& positions,
                                    const Normals& normals, const Eigen::Vector3f* colour = nullptr,
                                    const std::vector<Eigen::Vector3f>* colours = nullptr) {
  InformationTerms t;
  const std::size_t k = std::size_t(ids.size());
  if (k == 0) return t;
  double normalChange = 0;  // sum |n - n_j|^2, multiplied by dbar below
  double colourChange = 0;  // sum |c - c_j|^2
  for (std::size_t j = 0; j < k; ++j) {
    const Eigen::Vector3d dj = positions[ids[j]] - p;
    const Eigen::Vector3d& normal = normals[ids[j]];
    const double along = n.dot(dj);
    const double nn = n.dot(normal);
    // Plane normals carry no orientation: take n_j on the side of n.
    const Eigen::Vector3d nj = nn < 0 ? Eigen::Vector3d(-normal) : Eigen::Vector3d(normal);
    t.d += dj.squaredNorm();
    t.p += along * along;
    normalChange += (n - nj).squaredNorm();
    const double u = (n + nj).dot(dj);
    t.u += u * u;
    if (colour && colours) colourChange += double(((*colour) - (*colours)[ids[j]]).squaredNorm());
  }
  const double dbar = t.d / double(k);
  t.c = normalChange * dbar;
  t.colour = colourChange * dbar;
  return t;
}

/// Unit normal of the least-squares plane through `centre` and `points` (PCA of the coordinates
/// centred on `centre`, so that far-from-origin coordinates keep their precision; the
/// eigenvector of the smallest eigenvalue). Its sign is arbitrary but deterministic. Fewer than
/// two points besides the centre, or all collinear: some unit vector perpendicular to them
/// (+z when nothing is known).
Eigen::Vector3d leastSquaresNormal(const Eigen::Vector3d& centre,
                                   const std::vector<Eigen::Vector3d>& points);

}  // namespace pf::pointcloud
