// Loads a checkpoint, evaluates r at a point, bounds r over the domain box and
// checks the bound holds at the point: the installed library end to end.
#include <asnde/asnde.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const asnde::Model model = asnde::load_checkpoint(argv[1]);
  const asnde::Box box = model.domain.joint();
  const Eigen::VectorXd z = box.center();
  const asnde::ResidualEvaluator eval(model);
  const double r = asnde::lambda_max_sym(eval.detail(z.data()).S);
  const asnde::BoxBounds b = asnde::bound_box(model, box.lo, box.hi, asnde::Bounder::kAffine, {});
  std::printf("asnde-audit %s: r(centre) = %.17g, r over the box <= %.17g\n", ASNDE_VERSION, r, b.r_upper);
  return r <= b.r_upper ? 0 : 1;
}
