#!/usr/bin/env sh
# The paper's example (data/paper_example/README.md): runs the coarse (8 x 4), the
# refined (32 x 16) and the softening-trigger (8 x 4) model and draws their pictures.
# Needs only the Rust toolchain.
#   sh scripts/paper_example.sh          (from the repository root)
set -eu
cd "$(dirname "$0")/.."
cargo build --release --quiet
flem=./target/release/flem
dir=data/paper_example
for name in paper_example paper_example_fine paper_example_band; do
    "$flem" run "$dir/$name.toml"
    "$flem" plot "$dir/$name.h5" --frame last -o "$dir/${name}_mesh.png"
    "$flem" plot "$dir/$name.h5" --frame last --field shear -o "$dir/${name}_shear.png"
    "$flem" plot "$dir/$name.h5" --history push --versus delta -o "$dir/${name}_curve.png"
done
echo
echo "pictures: $dir/*_mesh.png (deformed mesh at t = 1 s, plastic state, separated points),"
echo "          $dir/*_shear.png (max shear stress), $dir/*_curve.png (push vs delta)"
echo "the curve in Python: python3 scripts/read_curve.py $dir/paper_example.h5"
