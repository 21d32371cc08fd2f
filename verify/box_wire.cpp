#include "verify/box_wire.hpp"

#include <cstring>

#include "models/error.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde::wire {

void Writer::vec(const Eigen::VectorXd& v) {
  u64(static_cast<std::uint64_t>(v.size()));
  raw(v.data(), sizeof(double) * static_cast<std::size_t>(v.size()));
}

void Writer::doubles(const std::vector<double>& v) {
  u64(v.size());
  raw(v.data(), sizeof(double) * v.size());
}

void Writer::str(const std::string& s) {
  u64(s.size());
  raw(s.data(), s.size());
}

void Reader::raw(void* out, std::size_t n) {
  if (static_cast<std::size_t>(end_ - p_) < n) throw InternalError("a message between ranks ended early");
  if (n == 0) return;
  std::memcpy(out, p_, n);
  p_ += n;
}

std::uint64_t Reader::u64() {
  std::uint64_t v;
  raw(&v, sizeof v);
  return v;
}
std::int32_t Reader::i32() {
  std::int32_t v;
  raw(&v, sizeof v);
  return v;
}
double Reader::f64() {
  double v;
  raw(&v, sizeof v);
  return v;
}

Eigen::VectorXd Reader::vec() {
  const std::uint64_t n = u64();
  if (n > static_cast<std::uint64_t>(end_ - p_) / sizeof(double)) throw InternalError("a message between ranks ended early");
  Eigen::VectorXd v(static_cast<Eigen::Index>(n));
  raw(v.data(), sizeof(double) * n);
  return v;
}

std::vector<double> Reader::doubles() {
  const std::uint64_t n = u64();
  if (n > static_cast<std::uint64_t>(end_ - p_) / sizeof(double)) throw InternalError("a message between ranks ended early");
  std::vector<double> v(n);
  raw(v.data(), sizeof(double) * n);
  return v;
}

std::string Reader::str() {
  const std::uint64_t n = u64();
  if (n > static_cast<std::uint64_t>(end_ - p_)) throw InternalError("a message between ranks ended early");
  std::string s(p_, n);
  p_ += n;
  return s;
}

void put(Writer& w, const BoxBounds& b) {
  for (double v : {b.r_lower, b.r_upper, b.metric_eig_min_lower, b.metric_eig_max_upper, b.b_u_upper, b.b_w_upper})
    w.f64(v);
}

BoxBounds get_bounds(Reader& r) {
  BoxBounds b;
  b.r_lower = r.f64();
  b.r_upper = r.f64();
  b.metric_eig_min_lower = r.f64();
  b.metric_eig_max_upper = r.f64();
  b.b_u_upper = r.f64();
  b.b_w_upper = r.f64();
  return b;
}

void put(Writer& w, const std::shared_ptr<const CutSlices>& cuts) {
  if (!cuts) {
    w.u64(0);
    return;
  }
  w.u64(cuts->size() + 1);
  for (const FormsCut& c : *cuts) {
    w.vec(c.forms_lo);
    w.vec(c.forms_hi);
    w.doubles(c.h);
    w.f64(c.certified_below);
    w.f64(c.violated_above);
  }
}

std::shared_ptr<const CutSlices> get_cuts(Reader& r) {
  const std::uint64_t n = r.u64();
  if (n == 0) return nullptr;
  CutSlices cuts;
  for (std::uint64_t i = 1; i < n; ++i) {
    FormsCut c;
    c.forms_lo = r.vec();
    c.forms_hi = r.vec();
    c.h = r.doubles();
    c.certified_below = r.f64();
    c.violated_above = r.f64();
    cuts.push_back(std::move(c));
  }
  return std::make_shared<const CutSlices>(std::move(cuts));
}

void put(Writer& w, const BoxTask& t) {
  w.vec(t.lo);
  w.vec(t.hi);
  put(w, t.parent);
}

BoxTask get_task(Reader& r) {
  BoxTask t;
  t.lo = r.vec();
  t.hi = r.vec();
  t.parent = get_bounds(r);
  return t;
}

void put(Writer& w, const BoxOutcome& o) {
  put(w, o.b);
  w.i32(o.decided_by);
  w.vec(o.score);
  w.i32(o.axis);
  w.u64(o.kids.size());
  for (const BoxOutcome::Kid& k : o.kids) {
    w.vec(k.lo);
    w.vec(k.hi);
    w.f64(k.volume_share);
    put(w, k.bounds);
    put(w, k.cut);
    w.i32(k.from_forms ? 1 : 0);
  }
  w.u64(o.leaf_pieces.size());
  for (const BoxOutcome::Piece& p : o.leaf_pieces) {
    w.vec(p.lo);
    w.vec(p.hi);
    w.f64(p.volume_share);
    w.i32(static_cast<std::int32_t>(p.verdict));
    put(w, p.bounds);
    w.i32(p.from_forms ? 1 : 0);
  }
  w.u64(o.sub_boxes);
  put(w, o.cut);
  w.i32(o.centre_violates ? 1 : 0);
  w.f64(o.centre_r_lower);
  w.vec(o.centre);
}

BoxOutcome get_outcome(Reader& r) {
  BoxOutcome o;
  o.b = get_bounds(r);
  o.decided_by = r.i32();
  o.score = r.vec();
  o.axis = r.i32();
  const std::uint64_t kids = r.u64();
  for (std::uint64_t i = 0; i < kids; ++i) {
    BoxOutcome::Kid k;
    k.lo = r.vec();
    k.hi = r.vec();
    k.volume_share = r.f64();
    k.bounds = get_bounds(r);
    k.cut = get_cuts(r);
    k.from_forms = r.i32() != 0;
    o.kids.push_back(std::move(k));
  }
  const std::uint64_t pieces = r.u64();
  for (std::uint64_t i = 0; i < pieces; ++i) {
    BoxOutcome::Piece p;
    p.lo = r.vec();
    p.hi = r.vec();
    p.volume_share = r.f64();
    const std::int32_t v = r.i32();
    if (v < 0 || v > static_cast<std::int32_t>(Verdict::kUndecided)) throw InternalError("a message between ranks holds no verdict");
    p.verdict = static_cast<Verdict>(v);
    p.bounds = get_bounds(r);
    p.from_forms = r.i32() != 0;
    o.leaf_pieces.push_back(std::move(p));
  }
  o.sub_boxes = r.u64();
  o.cut = get_cuts(r);
  o.centre_violates = r.i32() != 0;
  o.centre_r_lower = r.f64();
  o.centre = r.vec();
  return o;
}

}  // namespace asnde::wire
