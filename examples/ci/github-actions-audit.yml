# An example GitHub Actions workflow (copy to .github/workflows/): audits a shipped
# checkpoint with asnde-audit on Debian 12 and fails the build when the certificate
# does not cover the box. Trains nothing; about two minutes on a 2-core runner.
name: certificate-audit
on: [push, pull_request]
jobs:
  audit:
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - run: apt-get update && apt-get install -y --no-install-recommends git ca-certificates
      - uses: actions/checkout@v4
      - name: Build asnde-audit
        run: |
          bash scripts/setup-debian.sh
          cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DASNDE_PORTABLE=ON
          cmake --build build -j2 --target asnde-audit
      - name: Audit and gate
        env:
          MAX_VIOLATION_RATE: "1%"
          MIN_CERTIFIED_FRACTION: "0.99"
          MAX_UNDECIDED_FRACTION: "0.01"
        # Replace the checkpoint with your own; --verify-time 0 with a box budget makes
        # the verdict independent of the runner's speed.
        run: bash examples/ci/audit-gate.sh build/asnde-audit bench/paper-size.json audit-out --verify-time 0 --verify-boxes 50000
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: certificate-audit
          path: audit-out/
      - uses: mikepenz/action-junit-report@v4
        if: always()
        with:
          report_paths: audit-out/gate-junit.xml
