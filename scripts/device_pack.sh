# Packs what a lent-GPU call should carry besides the wheels (../shared/GPU.md), under the 64 MiB limit:
#   bash scripts/device_pack.sh [DATASET_DIR ...]      e.g. data/door-gesture-4533775e1b
# 1. Strips mujoco-mjx's test models (6.5 MB the project never loads) from the wheel in .whl/.
# 2. Packs each dataset folder into .gpu/<name>.tar.xz (a door or pick dataset: 58 MB -> 15-20 MB);
#    scripts/device_env.sh unpacks them there, so a call need not spend minutes recording demos.
# Then name ".whl" and ".gpu" in the call's carry (both git-ignored: .git/info/exclude).
set -euo pipefail
mkdir -p .gpu
for whl in .whl/mujoco_mjx-*.whl; do
    [ -f "$whl" ] || continue
    python3 - "$whl" <<'PY'
import os, sys, zipfile
src = sys.argv[1]
with zipfile.ZipFile(src) as z:
    if not any(i.filename.startswith("mujoco/mjx/test_data/") for i in z.infolist()):
        sys.exit(0)
    tmp = src + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
        for i in z.infolist():
            if i.filename.startswith("mujoco/mjx/test_data/"):
                continue
            data = z.read(i)
            if i.filename.endswith("RECORD"):
                data = b"\n".join(l for l in data.split(b"\n") if not l.startswith(b"mujoco/mjx/test_data/"))
            out.writestr(i, data)
os.replace(tmp, src)
print("stripped the test models from", src)
PY
done
for d in "$@"; do
    [ -f "$d/metadata.json" ] || { echo "error: $d is not a dataset folder (no metadata.json)" >&2; exit 2; }
    tar cf - "$d" | xz -9e -T2 > ".gpu/$(basename "$d").tar.xz"
done
du -ch .whl/* .gpu/*.tar.xz 2>/dev/null | tail -n 1
