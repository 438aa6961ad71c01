#!/usr/bin/env sh
# Direct shear with the softening trigger (data/direct_shear/README.md): runs the 8 x 4
# and the 32 x 16 model and draws their pictures. Needs only the Rust toolchain.
#   sh scripts/direct_shear.sh          (from the repository root)
set -eu
cd "$(dirname "$0")/.."
cargo build --release --quiet
flem=./target/release/flem
dir=data/direct_shear
for name in direct_shear direct_shear_fine; do
    "$flem" run "$dir/$name.toml"
    "$flem" plot "$dir/$name.h5" --frame last -o "$dir/${name}_mesh.png"
    "$flem" plot "$dir/$name.h5" --frame last --field plastic_strain -o "$dir/${name}_strain.png"
    "$flem" plot "$dir/$name.h5" --history push --versus delta -o "$dir/${name}_curve.png"
done
echo
echo "pictures: $dir/*_mesh.png (deformed mesh at the end, separated points),"
echo "          $dir/*_strain.png (plastic shear strain), $dir/*_curve.png (push vs delta)"
