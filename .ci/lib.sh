# Shared by .ci/run and the steps in .ci/steps/: sourced, never run.
#
# ci_apt_install PKG...   install Debian packages (one `apt-get update` per CI run)
# ci_time LABEL CMD...    run CMD, print its wall time under LABEL (for the CI time budget)

CI_STATE_DIR=${CI_STATE_DIR:-${TMPDIR:-/tmp}/sms-ci-$(id -u)}
mkdir -p "$CI_STATE_DIR"

ci_sudo() {
  if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

ci_apt_install() {
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ ! -e "$CI_STATE_DIR/apt-updated" ]; then
    ci_sudo apt-get update -qq && touch "$CI_STATE_DIR/apt-updated"
  fi
  ci_sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

ci_time() {
  local label=$1; shift
  local start=$SECONDS
  "$@"
  echo "== $label: $((SECONDS - start)) s"
}
