#!/usr/bin/env bash
# The documentation's pictures, made from their sources:
#   docs/img/rulegraph.dot, .svg  the workflow's own `snakemake --rulegraph` of config.yaml, drawn by graphviz's dot;
#                                 tests/test_docs_site.py checks that the .dot equals what the workflow gives now
#                                 and that the picture shows its rules (rerun this after adding or removing a rule);
#   docs/img/fig_results.png      the CPU study snapshot's results figure (docs/cpu-study/fig_results.pdf), for the
#                                 README (rerun this when that snapshot is replaced).
set -euo pipefail
cd "$(dirname "$0")/.."
out=docs/img
mkdir -p "$out"
.venv/bin/snakemake --rulegraph --forceall --quiet --cores 1 2>/dev/null > "$out/rulegraph.raw.tmp"
# Snakemake lists the edges in no fixed order: sort them, so that the file changes only when the graph does.
{ grep -v -e '->' -e '^}[[:space:]]*$' "$out/rulegraph.raw.tmp"; grep -e '->' "$out/rulegraph.raw.tmp" | sort -V; echo '}'; } \
  > "$out/rulegraph.dot.tmp"
rm "$out/rulegraph.raw.tmp"
mv "$out/rulegraph.dot.tmp" "$out/rulegraph.dot"
dot -Tsvg "$out/rulegraph.dot" > "$out/rulegraph.svg.tmp"
mv "$out/rulegraph.svg.tmp" "$out/rulegraph.svg"
# pdftoppm (poppler-utils, installed by tools/install.sh) appends .png to the name it is given
pdftoppm -png -r 90 -singlefile docs/cpu-study/fig_results.pdf "$out/fig_results.tmp"
mv "$out/fig_results.tmp.png" "$out/fig_results.png"
echo "wrote $out/rulegraph.dot, $out/rulegraph.svg and $out/fig_results.png"
