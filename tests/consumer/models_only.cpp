// The models layer alone: a checkpoint and r at its domain's centre.
#include <models/checkpoint.hpp>
#include <models/residual.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const asnde::Model model = asnde::load_checkpoint(argv[1]);
  const Eigen::VectorXd z = model.domain.joint().center();
  std::printf("%.17g\n", asnde::lambda_max_sym(asnde::ResidualEvaluator(model).detail(z.data()).S));
  return 0;
}
