#pragma once
// The bytes a round's boxes and outcomes travel as between processes
// (verify/mpi_rounds.hpp): doubles and integers as their native bytes, so that
// every value arrives bit for bit (the ranks of one run are the same build on
// machines of one kind; mpi_rounds checks the build). A message that does not
// decode is an InternalError: only this program writes them.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "verify/box_step.hpp"

namespace asnde::wire {

/// Appends values to a byte buffer.
class Writer {
 public:
  void u64(std::uint64_t v) { raw(&v, sizeof v); }
  void i32(std::int32_t v) { raw(&v, sizeof v); }
  void f64(double v) { raw(&v, sizeof v); }
  void vec(const Eigen::VectorXd& v);
  void doubles(const std::vector<double>& v);
  void str(const std::string& s);
  const std::string& bytes() const { return buf_; }
  std::string take() { return std::move(buf_); }

 private:
  // (An empty vector's data() may be null, which append and memcpy must not get.)
  void raw(const void* p, std::size_t n) {
    if (n > 0) buf_.append(static_cast<const char*>(p), n);
  }
  std::string buf_;
};

/// Reads them back in the same order; throws InternalError past the end.
class Reader {
 public:
  Reader(const char* data, std::size_t size) : p_(data), end_(data + size) {}
  explicit Reader(const std::string& s) : Reader(s.data(), s.size()) {}
  std::uint64_t u64();
  std::int32_t i32();
  double f64();
  Eigen::VectorXd vec();
  std::vector<double> doubles();
  std::string str();
  bool done() const { return p_ == end_; }

 private:
  void raw(void* out, std::size_t n);
  const char* p_;
  const char* end_;
};

void put(Writer& w, const BoxBounds& b);
BoxBounds get_bounds(Reader& r);
void put(Writer& w, const std::shared_ptr<const CutSlices>& cuts);
std::shared_ptr<const CutSlices> get_cuts(Reader& r);
void put(Writer& w, const BoxTask& t);
BoxTask get_task(Reader& r);
void put(Writer& w, const BoxOutcome& o);
BoxOutcome get_outcome(Reader& r);

}  // namespace asnde::wire
