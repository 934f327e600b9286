# Sourced by the device scripts: installs the carried wheels (.whl/, see the device README) into
# /tmp/site and sets the environment the run scripts need there.
# Installed once per set of wheels, into a fresh folder moved into place: every `device_arms.sh start`
# sources this, and on 2026-12-24 a reinstall over /tmp/site while the first arm was importing
# from it killed that arm ("cannot import name 'support' from 'mujoco.mjx._src'",
# results/device_log.md).
wheel_set=$(for wheel in .whl/*.whl; do echo "$(basename "$wheel") $(stat -c %s "$wheel")"; done | md5sum)
if [[ "$(cat /tmp/site/.wheel_set 2>/dev/null)" != "$wheel_set" ]]; then
  rm -rf /tmp/site.new
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir \
    --target /tmp/site.new .whl/*.whl
  echo "$wheel_set" > /tmp/site.new/.wheel_set
  rm -rf /tmp/site && mv /tmp/site.new /tmp/site
fi
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
