#!/bin/bash
# The report's LaTeX compiles with pdflatex: the table in a document with
# booktabs, and every PGFPlots figure through the generated preview.tex. Skipped
# (exit 77) with a message when pdflatex, booktabs or pgfplots is not installed
# (Debian: apt-get install texlive-latex-recommended texlive-pictures; .ci/run
# installs them).
# usage: report_latex.sh ASNDE_AUDIT TEST_DATA_DIR
set -u
exe=$1
data=$2
if ! command -v pdflatex > /dev/null || ! kpsewhich booktabs.sty > /dev/null || ! kpsewhich pgfplots.sty > /dev/null; then
  echo "SKIP: pdflatex with booktabs and pgfplots is not installed (apt-get install texlive-latex-base texlive-latex-recommended texlive-pictures)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$exe" report "$data/report/demo-audit.json" "$data/report/margin-audit.json" "$data/report/trained-duffing-audit.json" \
    --labels "Demo,Margin_model,AS-NDE & co." --latex "$work/table.tex" --figures "$work/fig" 2> /dev/null || exit 1
cat > "$work/doc.tex" <<'TEX'
\documentclass{article}
\usepackage{booktabs}
\begin{document}
\input{table.tex}
\end{document}
TEX
fail=0
(cd "$work" && pdflatex -interaction=nonstopmode -halt-on-error doc.tex > doc.out 2>&1) || { tail -20 "$work/doc.out"; fail=1; }
[ -s "$work/doc.pdf" ] && echo "ok: the table compiles" || { echo "FAIL: the table does not compile"; fail=1; }
(cd "$work/fig" && pdflatex -interaction=nonstopmode -halt-on-error preview.tex > preview.out 2>&1) || { tail -20 "$work/fig/preview.out"; fail=1; }
[ -s "$work/fig/preview.pdf" ] && echo "ok: the figures compile" || { echo "FAIL: the figures do not compile"; fail=1; }
exit $fail
