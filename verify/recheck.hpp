#pragma once
// Independent re-verification of a certificate written by `verify --boxes`: every
// box claimed certified or violated is bounded again from scratch (both
// bounders; a box with a `forms_box` that holds it also from that box's forms
// restricted to it, since its parent's forms may decide it where its own do
// not), every box must lie inside the checkpoint's domain, and no two boxes may
// overlap (so the volumes add up). Nothing from the run that made the
// certificate is trusted but the box coordinates (and forms boxes, which are
// only used after checking that they hold the box).
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "models/checkpoint.hpp"

namespace asnde {

struct RecheckResult {
  std::string file;
  bool confirmed = false;
  std::size_t boxes = 0, certified_claimed = 0, certified_confirmed = 0, violated_claimed = 0,
              violated_confirmed = 0, undecided = 0, outside_domain = 0, overlapping_pairs = 0;
  std::size_t cuts_claimed = 0, cuts_confirmed = 0;  ///< undecided boxes with a cut
  double certified_volume_fraction_of_domain = 0;  ///< of the confirmed certified boxes and cut parts
  double violated_volume_fraction_of_domain = 0;   ///< of the confirmed violated boxes and cut parts
  double claimed_certified_fraction = 0;           ///< the certificate's own figure (of its region)
  std::vector<std::string> problems;               ///< the first few, for the report
  double wall_s = 0;
};

RecheckResult recheck_certificate(const Model& model, const std::string& cert_file);
nlohmann::json recheck_json(const RecheckResult& r);
std::string recheck_summary(const RecheckResult& r);

}  // namespace asnde
