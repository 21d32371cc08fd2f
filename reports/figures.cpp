#include "reports/figures.hpp"
#include "asnde/version.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <tuple>

#include "models/error.hpp"
#include "reports/report_table.hpp"

namespace asnde {

namespace {

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// A tick label: 4 significant digits.
std::string tick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// The colour scale diverges at r = 0 with a limit for each sign: blue from white
// at 0 to full at the most negative finite r, red to full at the largest r. A
// positive r (a violation) is never paler than kTint of the red, however small
// against the largest: with one symmetric scale, r = 0.01 beside r = -5 was
// almost white.
constexpr double kTint = 0.25;
struct ColourScale {
  double neg = 1, pos = 1;  // |most negative r|, largest r (1 where a sign is absent)
  /// Where v lies on the colour bar: -1 (full blue) .. 0 (white) .. 1 (full red).
  double position(double v) const {
    if (!std::isfinite(v)) return v > 0 ? 1.0 : -1.0;
    if (v > 0) return kTint + (1 - kTint) * std::min(v / pos, 1.0);
    if (v < 0) return -std::min(-v / neg, 1.0);
    return 0;
  }
};
ColourScale colour_scale(const SliceData& s) {
  ColourScale c;
  double neg = 0, pos = 0;
  for (double v : s.r)
    if (std::isfinite(v)) neg = std::max(neg, -v), pos = std::max(pos, v);
  if (neg > 0) c.neg = neg;
  if (pos > 0) c.pos = pos;
  return c;
}

// The colour at a colour-bar position t in [-1, 1].
std::string svg_color(double t) {
  t = std::clamp(t, -1.0, 1.0);
  // blue (33,102,172) - white (247,247,247) - red (178,24,43)
  const double w[3] = {247, 247, 247}, b[3] = {33, 102, 172}, r[3] = {178, 24, 43};
  const double* end = t < 0 ? b : r;
  t = std::fabs(t);
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(std::lround(w[0] + t * (end[0] - w[0]))),
                static_cast<int>(std::lround(w[1] + t * (end[1] - w[1]))),
                static_cast<int>(std::lround(w[2] + t * (end[2] - w[2]))));
  return buf;
}

// "x1" -> "x_{1}", "udot2" -> "\dot u_{2}" (math mode).
std::string tex_coordinate(const std::string& name) {
  std::size_t k = 0;
  while (k < name.size() && std::isalpha(static_cast<unsigned char>(name[k]))) ++k;
  const std::string base = name.substr(0, k), index = name.substr(k);
  return (base == "udot" ? std::string("\\dot u") : base) + (index.empty() ? "" : "_{" + index + "}");
}

}  // namespace

bool read_slice(const AuditDocument& d, SliceData& s) {
  if (!d.doc.contains("slice") || d.doc["slice"].is_null()) return false;
  auto num = [&](const std::string& p) {
    const nlohmann::json& v = d.at(p);
    if (!v.is_number()) throw InputError(d.file, p, "expected a number");
    return v.get<double>();
  };
  auto str = [&](const std::string& p) {
    const nlohmann::json& v = d.at(p);
    if (!v.is_string()) throw InputError(d.file, p, "expected a string");
    return v.get<std::string>();
  };
  s.name_a = str("/slice/axes/0");
  s.name_b = str("/slice/axes/1");
  s.a_lo = num("/slice/a_range/0"), s.a_hi = num("/slice/a_range/1");
  s.b_lo = num("/slice/b_range/0"), s.b_hi = num("/slice/b_range/1");
  if (!(s.a_lo < s.a_hi) || !(s.b_lo < s.b_hi)) throw InputError(d.file, "/slice/a_range", "expected lo < hi");
  const double K = num("/slice/resolution");
  if (!(K >= 2 && K <= 1024 && K == std::floor(K)))
    throw InputError(d.file, "/slice/resolution", "expected an integer in [2, 1024]");
  s.resolution = static_cast<int>(K);
  const nlohmann::json& rows = d.at("/slice/r");
  if (!rows.is_array() || rows.size() != static_cast<std::size_t>(K))
    throw InputError(d.file, "/slice/r", "expected " + std::to_string(s.resolution) + " rows");
  s.r.clear();
  for (std::size_t j = 0; j < rows.size(); ++j) {
    const std::string pj = "/slice/r/" + std::to_string(j);
    if (!rows[j].is_array() || rows[j].size() != rows.size())
      throw InputError(d.file, pj, "expected " + std::to_string(s.resolution) + " values");
    for (std::size_t i = 0; i < rows[j].size(); ++i) {
      const nlohmann::json& v = rows[j][i];
      if (v.is_null())
        s.r.push_back(std::numeric_limits<double>::infinity());
      else if (v.is_number())
        s.r.push_back(v.get<double>());
      else
        throw InputError(d.file, pj + "/" + std::to_string(i), "expected a number or null");
    }
  }
  s.rects.clear();
  const nlohmann::json& boxes = d.at("/slice/boxes");
  for (std::size_t k = 0; k < boxes.size(); ++k) {
    const std::string p = "/slice/boxes/" + std::to_string(k);
    const std::string v = str(p + "/verdict");
    if (v != "certified" && v != "violated") throw InputError(d.file, p + "/verdict", "expected certified or violated");
    s.rects.push_back({num(p + "/a/0"), num(p + "/a/1"), num(p + "/b/0"), num(p + "/b/1"),
                       v == "certified" ? Verdict::kCertified : Verdict::kViolated});
  }
  merge_slice_rects(s.rects);
  return true;
}

std::vector<std::array<double, 4>> zero_contour(const SliceData& s) {
  std::vector<std::array<double, 4>> segs;
  const int K = s.resolution;
  auto val = [&](int i, int j) {
    const double v = s.at(i, j);
    return std::isfinite(v) ? v : std::numeric_limits<double>::max();
  };
  // The crossing on the edge between grid points p (value vp) and q (value vq).
  auto cross = [](double pa, double pb, double vp, double qa, double qb, double vq) {
    const double t = vp / (vp - vq);
    return std::array<double, 2>{pa + t * (qa - pa), pb + t * (qb - pb)};
  };
  for (int i = 0; i + 1 < K; ++i)
    for (int j = 0; j + 1 < K; ++j) {
      // Corners counter-clockwise: (i, j), (i+1, j), (i+1, j+1), (i, j+1); "inside" = r > 0.
      const int ci[4] = {i, i + 1, i + 1, i}, cj[4] = {j, j, j + 1, j + 1};
      double v[4];
      int mask = 0;
      for (int c = 0; c < 4; ++c) {
        v[c] = val(ci[c], cj[c]);
        if (v[c] > 0) mask |= 1 << c;
      }
      if (mask == 0 || mask == 15) continue;
      std::vector<std::array<double, 2>> pts;  // crossings on the 4 edges, in edge order
      int edge_of[4];
      for (int e = 0; e < 4; ++e) {
        const int p = e, q = (e + 1) % 4;
        edge_of[e] = -1;
        if ((v[p] > 0) != (v[q] > 0)) {
          edge_of[e] = static_cast<int>(pts.size());
          pts.push_back(cross(s.a_of(ci[p]), s.b_of(cj[p]), v[p], s.a_of(ci[q]), s.b_of(cj[q]), v[q]));
        }
      }
      if (pts.size() == 2) {
        segs.push_back({pts[0][0], pts[0][1], pts[1][0], pts[1][1]});
      } else if (pts.size() == 4) {
        // Saddle: decide by the centre value (average of the corners).
        const double centre = 0.25 * (v[0] + v[1] + v[2] + v[3]);
        // Corners 0 and 2 share a sign, 1 and 3 the other. If the centre sides with 0 and 2,
        // they are joined through it and the contour cuts off corners 1 (edges 0, 1) and 3
        // (edges 2, 3); otherwise it cuts off corners 0 (edges 3, 0) and 2 (edges 1, 2).
        const bool cut_02 = (centre > 0) != (v[0] > 0);
        auto seg = [&](int e1, int e2) {
          const auto& p = pts[edge_of[e1]];
          const auto& q = pts[edge_of[e2]];
          segs.push_back({p[0], p[1], q[0], q[1]});
        };
        if (cut_02) {
          seg(3, 0);
          seg(1, 2);
        } else {
          seg(0, 1);
          seg(2, 3);
        }
      }
    }
  return segs;
}

std::string pgf_cdf(const std::vector<AuditDocument>& docs, const std::vector<std::string>& labels) {
  std::ostringstream t;
  t << "% Generated by asnde-audit " ASNDE_VERSION " report. Needs \\usepackage{pgfplots}.\n"
    << "% The empirical CDF of the sampled r = lambda_max(S) (interior; evidence): quantiles at p = k/"
    << (docs.empty() ? 0 : docs[0].r_cdf.size() - 1) << ".\n";
  t << "\\begin{tikzpicture}\n\\begin{axis}[width=\\columnwidth, height=5cm, xlabel={$r=\\lambda_{\\max}(S)$}, "
       "ylabel={fraction of samples $\\leq r$}, ymin=0, ymax=1, legend pos=south east, legend cell align=left, "
       "grid=major, grid style={gray!25}]\n";
  for (std::size_t i = 0; i < docs.size(); ++i) {
    const std::vector<double>& q = docs[i].r_cdf;
    t << "\\addplot+[mark=none, thick] coordinates {";
    for (std::size_t k = 0; k < q.size(); ++k) {
      if (!std::isfinite(q[k])) continue;
      t << (k % 8 == 0 ? "\n  " : " ") << "(" << g(q[k]) << "," << g(static_cast<double>(k) / (q.size() - 1))
        << ")";
    }
    t << "\n};\n\\addlegendentry{" << latex_escape(i < labels.size() ? labels[i] : docs[i].name) << "}\n";
  }
  t << "\\draw[dashed, gray] ({axis cs:0,0} |- {rel axis cs:0,0}) -- ({axis cs:0,0} |- {rel axis cs:0,1});\n";
  t << "\\end{axis}\n\\end{tikzpicture}\n";
  return t.str();
}

std::string pgf_heatmap(const SliceData& s, const std::string& title) {
  const ColourScale scale = colour_scale(s);
  const int K = s.resolution;
  std::ostringstream t;
  t << "% Generated by asnde-audit " ASNDE_VERSION " report. Needs \\usepackage{pgfplots}.\n"
    << "% r = lambda_max(S) on the slice " << s.name_a << "-" << s.name_b
    << " (point evaluations at cell centres: evidence), the r = 0 contour (black, interpolated: evidence),\n"
    << "% the verifier's certified boxes (green fill: proof) and violated boxes (dark red outline: proof).\n";
  t << "\\begin{tikzpicture}\n\\begin{axis}[width=0.9\\columnwidth, height=0.9\\columnwidth, "
    << "title={" << latex_escape(title) << "}, xlabel={$" << tex_coordinate(s.name_a) << "$}, ylabel={$"
    << tex_coordinate(s.name_b) << "$}, "
    << "xmin=" << g(s.a_lo) << ", xmax=" << g(s.a_hi) << ", ymin=" << g(s.b_lo) << ", ymax=" << g(s.b_hi)
    << ", enlargelimits=false, axis on top, colorbar, colorbar style={title={$r$}, ytick={-1,0," << g(kTint)
    << ",1}, yticklabels={" << tick(-scale.neg) << ",0,$0^+$," << tick(scale.pos) << "}}, "
    << "colormap={rb}{rgb255(0cm)=(33,102,172); rgb255(1cm)=(247,247,247); rgb255(2cm)=(178,24,43)}, "
    << "point meta min=-1, point meta max=1, unbounded coords=jump]\n";
  t << "% point meta: r mapped to [-1, 1], negative r by " << g(scale.neg) << ", positive r by " << g(scale.pos)
    << " from " << g(kTint) << " (a violation is never paler than that)\n";
  t << "\\addplot[matrix plot*, mesh/cols=" << K << ", mesh/ordering=x varies, point meta=explicit] coordinates {";
  for (int j = 0; j < K; ++j) {
    t << "\n ";
    for (int i = 0; i < K; ++i) {
      const double v = s.at(i, j);
      t << " (" << g(s.a_of(i)) << "," << g(s.b_of(j)) << ") [" << g(scale.position(v)) << "]";
    }
  }
  t << "\n};\n";
  for (const SliceRect& r : s.rects) {
    if (r.verdict == Verdict::kCertified)
      t << "\\fill[green!45!black, fill opacity=0.25] (axis cs:" << g(r.a_lo) << "," << g(r.b_lo) << ") rectangle (axis cs:"
        << g(r.a_hi) << "," << g(r.b_hi) << ");\n";
    else
      t << "\\draw[red!50!black, thin] (axis cs:" << g(r.a_lo) << "," << g(r.b_lo) << ") rectangle (axis cs:"
        << g(r.a_hi) << "," << g(r.b_hi) << ");\n";
  }
  const auto segs = zero_contour(s);
  if (!segs.empty()) {
    t << "\\addplot[black, thick, mark=none] coordinates {";
    for (std::size_t k = 0; k < segs.size(); ++k)
      t << (k % 4 == 0 ? "\n " : "") << " (" << g(segs[k][0]) << "," << g(segs[k][1]) << ") (" << g(segs[k][2])
        << "," << g(segs[k][3]) << ") (nan,nan)";
    t << "\n};\n";
  }
  t << "\\end{axis}\n\\end{tikzpicture}\n";
  return t.str();
}

std::string svg_heatmap(const SliceData& s, const std::string& title) {
  const ColourScale scale = colour_scale(s);
  const int K = s.resolution;
  const double W = 480, H = 480, L = 70, T = 40, CB = 60;  // plot size, margins, colour bar
  auto X = [&](double a) { return L + (a - s.a_lo) / (s.a_hi - s.a_lo) * W; };
  auto Y = [&](double b) { return T + H - (b - s.b_lo) / (s.b_hi - s.b_lo) * H; };
  auto esc = [](const std::string& in) {
    std::string o;
    for (char c : in) o += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
    return o;
  };
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << g(L + W + CB + 60) << "\" height=\"" << g(T + H + 60)
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  o << "<!-- Generated by asnde-audit " ASNDE_VERSION " report. r at cell centres and the r = 0 contour are point "
       "evaluations (evidence); green boxes are certified (proof), dark red outlines violated (proof). -->\n";
  o << "<text x=\"" << g(L + W / 2) << "\" y=\"20\" text-anchor=\"middle\">" << esc(title) << "</text>\n";
  const double cw = W / K, ch = H / K;
  for (int j = 0; j < K; ++j)
    for (int i = 0; i < K; ++i)
      o << "<rect x=\"" << g(L + i * cw) << "\" y=\"" << g(T + H - (j + 1) * ch) << "\" width=\"" << g(cw + 0.3)
        << "\" height=\"" << g(ch + 0.3) << "\" fill=\"" << svg_color(scale.position(s.at(i, j))) << "\"/>\n";
  for (const SliceRect& r : s.rects) {
    o << "<rect x=\"" << g(X(r.a_lo)) << "\" y=\"" << g(Y(r.b_hi)) << "\" width=\"" << g(X(r.a_hi) - X(r.a_lo))
      << "\" height=\"" << g(Y(r.b_lo) - Y(r.b_hi)) << "\" "
      << (r.verdict == Verdict::kCertified ? "fill=\"#1b7837\" fill-opacity=\"0.3\" stroke=\"#1b7837\" stroke-width=\"0.3\""
                      : "fill=\"none\" stroke=\"#67001f\" stroke-width=\"0.6\"")
      << "/>\n";
  }
  for (const auto& sg : zero_contour(s))
    o << "<line x1=\"" << g(X(sg[0])) << "\" y1=\"" << g(Y(sg[1])) << "\" x2=\"" << g(X(sg[2])) << "\" y2=\""
      << g(Y(sg[3])) << "\" stroke=\"black\" stroke-width=\"1.5\"/>\n";
  o << "<rect x=\"" << g(L) << "\" y=\"" << g(T) << "\" width=\"" << g(W) << "\" height=\"" << g(H)
    << "\" fill=\"none\" stroke=\"black\"/>\n";
  for (int k = 0; k <= 4; ++k) {
    const double a = s.a_lo + k * (s.a_hi - s.a_lo) / 4, b = s.b_lo + k * (s.b_hi - s.b_lo) / 4;
    o << "<text x=\"" << g(X(a)) << "\" y=\"" << g(T + H + 16) << "\" text-anchor=\"middle\">" << tick(a) << "</text>\n";
    o << "<text x=\"" << g(L - 6) << "\" y=\"" << g(Y(b) + 4) << "\" text-anchor=\"end\">" << tick(b) << "</text>\n";
  }
  o << "<text x=\"" << g(L + W / 2) << "\" y=\"" << g(T + H + 40) << "\" text-anchor=\"middle\">" << esc(s.name_a)
    << "</text>\n";
  o << "<text x=\"20\" y=\"" << g(T + H / 2) << "\" text-anchor=\"middle\" transform=\"rotate(-90 20 " << g(T + H / 2)
    << ")\">" << esc(s.name_b) << "</text>\n";
  const double bx = L + W + 20;
  // The bar: its upper half the positive r (from the tint up), its lower half the
  // negative r, each labelled with its own limit.
  for (int k = 0; k < 64; ++k) {
    const double t = 1 - 2.0 * (k + 0.5) / 64;
    const double pos = t > 0 ? kTint + (1 - kTint) * t : t;
    o << "<rect x=\"" << g(bx) << "\" y=\"" << g(T + k * H / 64) << "\" width=\"16\" height=\"" << g(H / 64 + 0.3)
      << "\" fill=\"" << svg_color(pos) << "\"/>\n";
  }
  o << "<text x=\"" << g(bx + 20) << "\" y=\"" << g(T + 10) << "\">" << tick(scale.pos) << "</text>\n";
  o << "<text x=\"" << g(bx + 20) << "\" y=\"" << g(T + H / 2 + 4) << "\">0</text>\n";
  o << "<text x=\"" << g(bx + 20) << "\" y=\"" << g(T + H) << "\">" << tick(-scale.neg) << "</text>\n";
  o << "<text x=\"" << g(bx) << "\" y=\"" << g(T - 8) << "\">r</text>\n";
  o << "</svg>\n";
  return o.str();
}

std::string figures_preview(const std::vector<std::string>& tex_files) {
  std::ostringstream t;
  t << "% Generated by asnde-audit " ASNDE_VERSION " report: pdflatex preview.tex shows every figure.\n"
    << "\\documentclass{article}\n\\usepackage[margin=2cm]{geometry}\n\\usepackage{pgfplots}\n"
    << "\\pgfplotsset{compat=1.16}\n\\begin{document}\n";
  for (const std::string& f : tex_files) t << "\\begin{figure}[p]\\centering\\input{" << f << "}\\end{figure}\n";
  t << "\\end{document}\n";
  return t.str();
}

}  // namespace asnde
