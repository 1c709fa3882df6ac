# Packs what a lent-GPU call should carry besides the wheels (../shared/GPU.md), under the 64 MiB limit:
#   bash scripts/device_pack.sh [DATASET_DIR ...]      e.g. data/door-gesture-4533775e1b
# 1. Strips what the project never loads from the wheels in .whl/: mujoco-mjx's test models (6.5 MB),
#    mujoco's experimental viewer, mujoco/experimental (studio, imgui: 16 MB compressed), and its
#    Filament renderer, interactive viewer and C headers (2.5 MB compressed: mujoco/_render_filament*,
#    which only mujoco.mjrf loads; mujoco/_simulate* and viewer.py; mujoco/include/).
# 2. Unpacks the stripped wheels, less their tests (*_test.py, testdata/), into .gpu/site.tar.xz (xz of
#    the installed files: 10.9 MB of wheels -> 6.0 MB), which scripts/device_env.sh unpacks as /tmp/site
#    in place of installing the wheels, so a call carries [".gpu/site.tar.xz"] and not ".whl".
# 3. Packs each dataset folder into .gpu/<name>.tar.xz (a door or pick dataset: 58 MB -> 15-20 MB);
#    scripts/device_env.sh unpacks them there, so a call need not spend minutes recording demos.
# Then name ".gpu/site.tar.xz" (and a dataset's .gpu/NAME.tar.xz) in the call's carry (.gpu is
# git-ignored: .git/info/exclude); ".whl" still works in its place, 4.9 MB more.
set -euo pipefail
mkdir -p .gpu
strip() {  # strip WHEEL_GLOB PREFIX: drops the wheel's files under PREFIX (and their RECORD lines)
    for whl in $1; do
        [ -f "$whl" ] || continue
        python3 - "$whl" "$2" <<'PY'
import os, sys, zipfile
src, prefix = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(src) as z:
    if not any(i.filename.startswith(prefix) for i in z.infolist()):
        sys.exit(0)
    tmp = src + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
        for i in z.infolist():
            if i.filename.startswith(prefix):
                continue
            data = z.read(i)
            if i.filename.endswith("RECORD"):
                data = b"\n".join(l for l in data.split(b"\n") if not l.startswith(prefix.encode()))
            out.writestr(i, data)
os.replace(tmp, src)
print("stripped", prefix, "from", src)
PY
    done
}
strip ".whl/mujoco_mjx-*.whl" mujoco/mjx/test_data/
for prefix in mujoco/experimental/ mujoco/_render_filament mujoco/_simulate mujoco/viewer.py mujoco/include/; do
    strip ".whl/mujoco-*.whl" "$prefix"
done
site=$(mktemp -d)
for whl in .whl/*.whl; do python3 -m zipfile -e "$whl" "$site/site"; done
find "$site/site" -name '*_test.py' -delete
find "$site/site" -type d \( -name testdata -o -name test_data -o -name __pycache__ \) -prune -exec rm -rf {} +
tar cf - -C "$site" site | xz -9e -T2 > .gpu/site.tar.xz && rm -rf "$site"
for d in "$@"; do
    [ -f "$d/metadata.json" ] || { echo "error: $d is not a dataset folder (no metadata.json)" >&2; exit 2; }
    tar cf - "$d" | xz -9e -T2 > ".gpu/$(basename "$d").tar.xz"
done
du -ch .gpu/*.tar.xz 2>/dev/null | tail -n 1
