#include <algorithm>
#include <cmath>
#include <vector>

#include "verify/affine_bounds_detail.hpp"

namespace asnde {

// The udot pieces of an undecided box along udot coordinate `axis`, the others
// kept at their whole range. The upper bound at a fixed udot_axis = t, U(t) (the
// largest over the other coordinates' vertices), is convex in t up to the
// direction search's tolerance (a maximum of sums of |affine in t|), so the
// certified set is an interval: U is evaluated at the kGrid + 1 points
// l + i (h - l) / kGrid, and from the longest run with U <= 0 each end is bisected
// kBisections times towards the nearest point with U > 0. Certified at both ends
// is certified between (S is affine in udot). Then each remaining end piece is
// tested for the violated verdict, whole, then its outer half, then its outer
// quarter (the Rayleigh bound is cheap). Convexity only guides the search: every
// piece's bounds are the piece's own, as bounding it as a box gives them. Pieces
// are never narrower than min_width. Empty when no piece is decided (requiring
// an eighth or a quarter of the range decided decides less).
std::vector<UdotPiece> udot_pieces(UdotVertexBounder& V, const std::vector<double>& ulo,
                                   const std::vector<double>& uhi, int axis, double min_width,
                                   const BoxBounds& box) {
  // On the trained Duffing AS-NDE tube at 30000 boxes, decided: grid 4 with 3
  // bisections 81.3%, 4 with 2 80.8%, 8 with 2 81.3%, 2 with 5 81.6%, 2 with 6
  // 81.8% (fixed bisection to 1/8 of the range: 79.9%; 1/32: 81.8% at 1.8x the time).
  constexpr int kGrid = 2, kBisections = 5;
  const std::size_t a = static_cast<std::size_t>(axis);
  const double l = ulo[a], h = uhi[a];
  auto with = [&](double t0, double t1, std::vector<double>& lo, std::vector<double>& hi) {
    lo = ulo;
    hi = uhi;
    lo[a] = t0;
    hi[a] = t1;
  };
  auto U = [&](double t) {
    std::vector<double> lo, hi;
    with(t, t, lo, hi);
    return V.upper(lo, hi);
  };
  auto lower = [&](double t0, double t1) {
    std::vector<double> lo, hi;
    with(t0, t1, lo, hi);
    return V.lower(lo, hi);
  };
  auto piece = [&](double t0, double t1, double r_lower, double r_upper) {
    UdotPiece p{axis, t0, t1, box};
    p.bounds.r_lower = std::max(r_lower, box.r_lower);
    p.bounds.r_upper = std::min(r_upper, box.r_upper);
    return p;
  };
  std::vector<UdotPiece> pieces;
  if (!((h - l) / kGrid > min_width)) return pieces;
  std::vector<double> t(kGrid + 1), u(kGrid + 1);
  for (int i = 0; i <= kGrid; ++i) {
    t[static_cast<std::size_t>(i)] = i == kGrid ? h : l + (h - l) * i / kGrid;
    u[static_cast<std::size_t>(i)] = U(t[static_cast<std::size_t>(i)]);
  }
  int best = -1, best_len = 0;
  for (int i = 0; i <= kGrid;) {
    int j = i;
    while (j <= kGrid && u[static_cast<std::size_t>(j)] <= 0) ++j;
    if (j - i > best_len) best = i, best_len = j - i;
    i = j + 1;
  }
  // Bisects between a point `bad` with U > 0 and `good` with U <= 0; returns the
  // good end.
  auto approach = [&](double bad, double good) {
    for (int k = 0; k < kBisections && std::fabs(good - bad) > 2 * min_width; ++k) {
      const double mid = 0.5 * (bad + good);
      (U(mid) <= 0 ? good : bad) = mid;
    }
    return good;
  };
  double c0 = h, c1 = h;  // the certified piece [c0, c1], if any
  if (best >= 0) {
    const std::size_t i0 = static_cast<std::size_t>(best), i1 = static_cast<std::size_t>(best + best_len - 1);
    c0 = i0 == 0 ? l : approach(t[i0 - 1], t[i0]);
    c1 = i1 == kGrid ? h : approach(t[i1 + 1], t[i1]);
    if (!(c1 > c0)) c0 = c1 = h;  // a single point: no piece
  }
  // An end piece [t0, t1] whose outer end (towards the box's udot bound) is t0
  // when outer_is_lo, else t1: violated whole, or on its outer half or quarter;
  // the rest undecided.
  auto end_piece = [&](double t0, double t1, bool outer_is_lo, std::vector<UdotPiece>& out) {
    if (!(t1 > t0)) return;
    for (double frac : {1.0, 0.5, 0.25}) {
      const double cut = outer_is_lo ? (frac == 1.0 ? t1 : t0 + (t1 - t0) * frac)
                                     : (frac == 1.0 ? t0 : t1 - (t1 - t0) * frac);
      if (frac < 1.0 && !((t1 - t0) * frac > min_width)) break;
      const double v0 = outer_is_lo ? t0 : cut, v1 = outer_is_lo ? cut : t1;
      const double lw = lower(v0, v1);
      if (lw > 0) {
        const double rest_u = box.r_upper;
        if (outer_is_lo) {
          out.push_back(piece(v0, v1, lw, rest_u));
          if (v1 < t1) out.push_back(piece(v1, t1, lower(v1, t1), rest_u));
        } else {
          if (v0 > t0) out.push_back(piece(t0, v0, lower(t0, v0), rest_u));
          out.push_back(piece(v0, v1, lw, rest_u));
        }
        return;
      }
    }
    out.push_back(piece(t0, t1, lower(t0, t1), box.r_upper));
  };
  if (c1 > c0) {
    end_piece(l, c0, true, pieces);
    std::vector<double> lo, hi;
    with(c0, c1, lo, hi);
    double pl = 0, pu = 0;
    V.bounds(lo, hi, pl, pu);  // the vertices c0, c1 are known: U <= 0 there
    pieces.push_back(piece(c0, c1, pl, pu));
    end_piece(c1, h, false, pieces);
  } else {
    // No certified piece: the ends may be violated.
    std::vector<UdotPiece> left, right;
    end_piece(l, 0.5 * (l + h), true, left);
    end_piece(0.5 * (l + h), h, false, right);
    for (const std::vector<UdotPiece>* side : {&left, &right})
      for (const UdotPiece& p : *side) {
        // Adjacent undecided pieces are one piece (one box to split, not two).
        if (!pieces.empty() && undecided(p.bounds.r_lower, p.bounds.r_upper) &&
            undecided(pieces.back().bounds.r_lower, pieces.back().bounds.r_upper)) {
          pieces.back() = piece(pieces.back().lo, p.hi, lower(pieces.back().lo, p.hi), box.r_upper);
          continue;
        }
        pieces.push_back(p);
      }
  }
  bool any_decided = false;
  for (const UdotPiece& p : pieces) any_decided = any_decided || !undecided(p.bounds.r_lower, p.bounds.r_upper);
  if (!any_decided) pieces.clear();
  return pieces;
}

}  // namespace asnde
