#!/usr/bin/env bash
# Regenerates every picture and number of docs/paper.md: the paper's Figs. 1(a), 6, 7 and 8
# rendered from the sequences in sequences/ and measured with `gemfire measure`.
#
#   scripts/paper-figures.sh                 full sizes; pictures and numbers.md in docs/paper/
#   scripts/paper-figures.sh --quick         small sizes, a few minutes; into a temporary folder
#   scripts/paper-figures.sh --out DIR       write the pictures and numbers.md to DIR
#
# Besides writing the numbers, it checks the directions of the paper's claims that hold
# (fewer wavelengths band more in Uniform mode; Stratified mode bands less than Uniform at
# the same N; a backlit quartz shows a red and a blue fringe of at least 5 pixels each, a
# constant index none; the prism-wall's F and C lines land within 2 % of the spectrum's
# width of Snell's law) and exits 1 if one fails, so CI runs the quick mode as a test.
# GEMFIRE names the binary (default target/release/gemfire).
set -euo pipefail
cd "$(dirname "$0")/.."

quick=0
out=""
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) quick=1 ;;
        --out) out="$2"; shift ;;
        *) echo "usage: $0 [--quick] [--out DIR]" >&2; exit 2 ;;
    esac
    shift
done
gemfire=${GEMFIRE:-target/release/gemfire}
[ -x "$gemfire" ] || { echo "no gemfire binary at $gemfire (cargo build --release)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
if [ -z "$out" ]; then
    if [ $quick -eq 1 ]; then out="$tmp/paper"; else out="docs/paper"; fi
fi
mkdir -p "$out"
results="$tmp/results.jsonl"
: >"$results"

if [ $quick -eq 1 ]; then
    s6=96; spp6=4; spp6ref=8; small6=0; s7spp=4; s8="200x60"; spp8=2
else
    s6=400; spp6=16; spp6ref=32; small6=160; s7spp=32; s8="800x240"; spp8=16
fi

# render SEQUENCE NAME ARGS…: one frame into $tmp/NAME/, fails loudly.
render() {
    local seq=$1 name=$2
    shift 2
    if ! "$gemfire" render "$seq" --frames 0 --out "$tmp/$name" --overwrite "$@" \
        >"$tmp/$name.log" 2>&1; then
        cat "$tmp/$name.log" >&2
        exit 1
    fi
    ls "$tmp/$name"/*.exr
}

# record FIGURE KEY JSON: one result line.
record() { printf '{"figure":"%s","key":"%s","value":%s}\n' "$1" "$2" "$3" >>"$results"; }

echo "Fig. 6: dispersive aliasing (${s6} px)" >&2
ref6=$(render sequences/fig6-pyramid.ron fig6-ref --resolution "${s6}x${s6}" --spp "$spp6ref" \
    --wavelengths 64 --wavelength-mode stratified)
for mode in uniform stratified; do
    for n in 3 6 9 16; do
        f=$(render sequences/fig6-pyramid.ron "fig6-$mode-$n" --resolution "${s6}x${s6}" \
            --spp "$spp6" --wavelengths "$n" --wavelength-mode "$mode")
        record fig6 "banding-$mode-$n" "$("$gemfire" measure banding "$f" "$ref6")"
        record fig6 "chroma-$mode-$n" "$("$gemfire" measure chroma "$f" "$ref6")"
        case "$mode-$n" in
            uniform-3 | uniform-6 | uniform-9 | stratified-9)
                "$gemfire" preview "$f" -o "$out/fig6-$mode-$n.png" 2>/dev/null ;;
        esac
    done
done
"$gemfire" preview "$ref6" -o "$out/fig6-reference.png" 2>/dev/null
if [ "$small6" -gt 0 ]; then
    # The same claim at a smaller image: 9 wavelengths against the reference at 160 px.
    refs=$(render sequences/fig6-pyramid.ron fig6-ref-small --resolution "${small6}x${small6}" \
        --spp "$spp6ref" --wavelengths 64 --wavelength-mode stratified)
    for n in 3 9; do
        f=$(render sequences/fig6-pyramid.ron "fig6-small-$n" --resolution "${small6}x${small6}" \
            --spp "$spp6" --wavelengths "$n" --wavelength-mode uniform)
        record fig6 "banding-small-uniform-$n" "$("$gemfire" measure banding "$f" "$refs")"
    done
fi

echo "Fig. 7: the backlit quartz" >&2
sed 's/Preset("quartz")/Constant(1.5442)/' sequences/fig7-quartz.ron >"$tmp/fig7-nd.ron"
sed 's/Preset("quartz")/Constant(1.502)/' sequences/fig7-quartz.ron >"$tmp/fig7-1502.ron"
for v in dispersive nd 1502; do
    seq=sequences/fig7-quartz.ron
    [ $v = dispersive ] || seq="$tmp/fig7-$v.ron"
    f=$(render "$seq" "fig7-$v" --spp "$s7spp")
    record fig7 "highlight-$v" "$("$gemfire" measure highlight "$f" --threshold 0.15 --threshold 0.3 --threshold 1.0)"
    "$gemfire" preview "$f" -o "$out/fig7-$v.png" 2>/dev/null
done

echo "Fig. 8: crystals on a mirror (${s8})" >&2
f=$(render sequences/fig8-crystals.ron fig8 --resolution "$s8" --spp "$spp8")
record fig8 coloured "$("$gemfire" measure coloured "$f")"
"$gemfire" preview "$f" -o "$out/fig8.png" 2>/dev/null

echo "Fig. 1(a): the prism's spectrum on a wall" >&2
# The white beam for the picture, a two-line lamp (F 486.1 nm, C 656.3 nm) for a second,
# and the lines' landing points on the wall against Snell's law.
extra=()
[ $quick -eq 1 ] && extra=(--resolution 160x90 --spp 2)
f=$(render sequences/prism-wall.ron fig1a "${extra[@]}")
"$gemfire" preview "$f" -o "$out/fig1a.png" 2>/dev/null
sed 's/spectrum: D65/spectrum: Lines([(486.1, 1.0), (656.3, 1.0)])/' \
    sequences/prism-wall.ron >"$tmp/fig1a-lines.ron"
f=$(render "$tmp/fig1a-lines.ron" fig1a-lines "${extra[@]}")
"$gemfire" preview "$f" -o "$out/fig1a-lines.png" 2>/dev/null
record fig1a lines "$("$gemfire" measure prism-wall sequences/prism-wall.ron 2>/dev/null)"

python3 - "$results" "$out/numbers.md" "$quick" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
val = {(r["figure"], r["key"]): r["value"] for r in rows}
quick = sys.argv[3] == "1"
out, fails = [], []

def check(ok, what):
    out.append(f"- {'ok' if ok else 'FAILED'}: {what}")
    if not ok:
        fails.append(what)

out.append("## Fig. 6\n")
out.append("| mode | N | plateau share | mean Δxy |")
out.append("| --- | --- | --- | --- |")
for mode in ["uniform", "stratified"]:
    for n in [3, 6, 9, 16]:
        b = val[("fig6", f"banding-{mode}-{n}")]["plateau_share"]
        c = val[("fig6", f"chroma-{mode}-{n}")]["mean_xy_error"]
        out.append(f"| {mode} | {n} | {b:.3f} | {c:.4f} |")
if ("fig6", "banding-small-uniform-9") in val:
    for n in [3, 9]:
        b = val[("fig6", f"banding-small-uniform-{n}")]["plateau_share"]
        out.append(f"\nAt 160 px, uniform N = {n}: plateau share {b:.3f}.")
u = [val[("fig6", f"banding-uniform-{n}")]["plateau_share"] for n in [3, 6, 9, 16]]
s9 = val[("fig6", "banding-stratified-9")]["plateau_share"]
out.append("")
check(u[0] > u[2] and u[1] > u[3], "Uniform: fewer wavelengths band more (N = 3 > 9, 6 > 16)")
check(s9 < u[2], "Stratified bands less than Uniform at N = 9")

out.append("\n## Fig. 7\n")
out.append("| index | pixels > 0.15 | > 0.3 | > 1.0 | fringes (px) | hues |")
out.append("| --- | --- | --- | --- | --- | --- |")
for v, label in [("dispersive", "quartz (dispersive)"), ("nd", "constant n_D = 1.5442"), ("1502", "constant 1.502")]:
    h = val[("fig7", f"highlight-{v}")]
    a = [x["pixels"] for x in h["areas"]]
    out.append(f"| {label} | {a[0]} | {a[1]} | {a[2]} | {h['fringes'][0]}, {h['fringes'][1]} | {''.join(h['hues'])} |")
d, nd, c = (val[("fig7", f"highlight-{v}")] for v in ["dispersive", "nd", "1502"])
out.append("")
check(min(d["fringes"]) >= 5 and sorted(d["hues"]) == ["b", "r"], "dispersive: a red and a blue fringe, each ≥ 5 px")
check(max(nd["fringes"]) == 0 and max(c["fringes"]) == 0, "constant index: no fringes")
area = lambda h, k: h["areas"][k]["pixels"]
for k, t in enumerate(["0.15", "0.3", "1.0"]):
    out.append(f"- area above {t}: 1.502 / dispersive = {area(c, k) / max(area(d, k), 1):.3f}, n_D / dispersive = {area(nd, k) / max(area(d, k), 1):.3f}")

out.append("\n## Fig. 8\n")
out.append("| object id | lit pixels | coloured share |")
out.append("| --- | --- | --- |")
for o in val[("fig8", "coloured")]["objects"]:
    out.append(f"| {o['id']} | {o['lit']} | {o['coloured_share']:.3f} |")

out.append("\n## Fig. 1(a)\n")
pw = val[("fig1a", "lines")]
out.append("| line | measured on the wall | analytic (Snell) | error / spectrum width |")
out.append("| --- | --- | --- | --- |")
for l in pw["lines"]:
    out.append(f"| {l['nm']} nm | {l['measured']:.5f} | {l['analytic']:.5f} | {l['error_share_of_width']:.2e} |")
out.append(f"\nSpectrum width (380–780 nm) on the wall: {pw['spectrum_width']:.4f} scene units.\n")
check(all(l["error_share_of_width"] <= 0.02 for l in pw["lines"]), "F and C lines within 2 % of the spectrum's width of Snell's law")
check(pw["lines"][1]["measured"] > pw["lines"][0]["measured"] if pw["lines"][1]["analytic"] > pw["lines"][0]["analytic"] else pw["lines"][1]["measured"] < pw["lines"][0]["measured"], "the lines in the analytic order (red deviated least)")

open(sys.argv[2], "w").write("\n".join(out) + "\n")
print("\n".join(out))
if fails:
    print(f"paper figures: {len(fails)} check(s) failed", file=sys.stderr)
    sys.exit(1)
PY
echo "pictures and numbers in $out" >&2
