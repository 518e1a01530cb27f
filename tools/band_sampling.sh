#!/bin/bash
# What averaging spectra over each band changes, against a 2 nm grid summed
# into the same bands (docs/physics.md, "Spectra over a band").
# Usage: tools/band_sampling.sh [OUT_DIR]   (needs target/release/shoal and python3)
set -euo pipefail
out=${1:-out/band_sampling}
mkdir -p "$out"
shoal=$(dirname "$0")/../target/release/shoal
scene() { # $1 = grid, $2 = sampling, $3 = photons
cat <<S
import std.water
import std.particles
import std.bottoms
bands $1 { sampling = $2 }
sun { zenith = 30 deg  irradiance = std.solar.extraterrestrial }
sky { radiance = std.sky.uniform(0.03 W/m^2/sr/nm) }
medium coastal {
    base = water.sea
    constituent phyto = particles.chlorophyll(2 mg/m^3, b550 = 0.3 /m)
    constituent cdom { a(λ) = 0.4 /m * exp(-0.014 /nm * (λ - 440 nm)) }
    constituent silt = particles.sediment(b550 = 1.5 /m, bb_ratio = 0.02, exponent = 1)
}
bottom { depth = 10 m  reflectance = bottoms.sand_like(0.3, 0.0005 /nm) }
sensor r = radiometer { depths = [0 m, 2 m, 5 m]  measure = [Ed, Eu, Lu] }
render { photons = $3  seed = 3 }
S
}
for s in 10 50; do
  h=$((s / 2))
  for m in mean centre; do
    scene "$((400 + h)) nm .. $((700 - h)) nm step $s nm" $m 4_000_000 > "$out/c${s}_$m.shoal"
  done
done
scene "401 nm .. 699 nm step 2 nm" mean 16_000_000 > "$out/fine.shoal"
for f in c10_mean c10_centre c50_mean c50_centre fine; do
  "$shoal" render "$out/$f.shoal" -o "$out/o_$f" > /dev/null
done
python3 - "$out" <<'PY'
import json, sys
d = sys.argv[1]
fine = json.load(open(f'{d}/o_fine/r.json'))
def ref(q, k, lo, hi):
    v = [x for c, x in zip(fine['bands_nm'], fine['quantities'][q][k]) if lo < c < hi]
    return sum(v) / len(v)
for step in (10, 50):
    runs = {m: json.load(open(f'{d}/o_c{step}_{m}/r.json')) for m in ('centre', 'mean')}
    print(f'{step} nm grid, relative error against the 2 nm grid summed into its bands:')
    for q, k in (('Ed', 0), ('Ed', 2), ('Eu', 0), ('Lu', 1)):
        row = []
        for m, r in runs.items():
            e = [r['quantities'][q][k][i] / ref(q, k, c - step / 2, c + step / 2) - 1
                 for i, c in enumerate(r['bands_nm'])]
            rms = (sum(x * x for x in e) / len(e)) ** 0.5
            row.append(f'{m}: worst {max(e, key=abs):+.3f}, RMS {rms:.3f}')
        print(f"  {q}({r['depths_m'][k]} m)  " + ' | '.join(row))
PY
