#!/usr/bin/env bash
# Runs ON the GPU machine, one call per part that scripts/stage_gpu_parts.sh cut (.whl/q1 .. .whl/qN, in any order):
#   bash .whl/qI/stage.sh
# Collects the part's files into /tmp/stage. Once all bundle.part<i> that bundle.parts counts and the bundle's checksum
# are there (the last two come with the last part), it rebuilds the bundle, checks it, installs its wheels into
# /tmp/site, writes /tmp/site/env.sh (source it before each later command) and unpacks Warp's kernel caches into
# /tmp/warpcache.
set -euo pipefail
mkdir -p /tmp/stage
cp "$(dirname "${BASH_SOURCE[0]}")"/* /tmp/stage/
cd /tmp/stage
if [[ ! -f bundle.sha256 || ! -f bundle.parts ]] || (( $(ls bundle.part[0-9]* 2>/dev/null | wc -l) < $(cat bundle.parts) )); then
  echo "staged so far: $(ls | grep -v stage.sh | tr '\n' ' ')"
  exit 0
fi
cat $(ls bundle.part[0-9]* | sort -V) > bundle.tar
sha256sum -c bundle.sha256
rm -rf bundle && mkdir bundle && tar xf bundle.tar -C bundle && rm bundle.tar bundle.part[0-9]*
cd bundle
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site ./*.whl
cat > /tmp/site/env.sh <<'ENV'
[[ -d /tmp/site ]] || { echo "STAGING GONE: this GPU machine is a fresh one; stage the wheels again" >&2; return 1 2>/dev/null || exit 1; }
export PYTHONPATH=/tmp/site:$PWD${PYTHONPATH:+:$PYTHONPATH}
export WARP_CACHE_PATH=/tmp/warpcache
ENV
for cache in warpcache*.tgz; do
  [[ -f "$cache" ]] && tar xzf "$cache" -C /tmp
done
source /tmp/site/env.sh
python3 -c "import warp, mujoco, mujoco_warp, rsl_rl, torch; print('staged: warp', warp.__version__, 'mujoco', mujoco.__version__, 'torch', torch.__version__, 'cuda', torch.cuda.is_available())"
echo "kernel cache: $(find /tmp/warpcache -name '*.cubin' 2>/dev/null | wc -l) binaries"
