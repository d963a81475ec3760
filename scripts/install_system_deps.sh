#!/usr/bin/env bash
# System libraries for headless MuJoCo rendering on the CPU (EGL with Mesa's software driver),
# and PostgreSQL for the shared MLflow server (`make mlflow-server`, scripts/mlflow_server.sh).
set -euo pipefail

RENDER_PACKAGES="libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6"
POSTGRES_PACKAGES="postgresql"

have_libs() {
    ldconfig -p 2>/dev/null | grep -q "libEGL_mesa.so" && ldconfig -p 2>/dev/null | grep -q "libOSMesa.so"
}

have_postgres() {
    "$(dirname "$0")/mlflow_server.sh" pg-bindir >/dev/null 2>&1
}

PACKAGES=""
have_libs || PACKAGES="$PACKAGES $RENDER_PACKAGES"
have_postgres || PACKAGES="$PACKAGES $POSTGRES_PACKAGES"
PACKAGES="${PACKAGES# }"

if [ -z "$PACKAGES" ]; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing system packages: $PACKAGES"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $PACKAGES >/dev/null
    exit 0
fi
if have_libs; then  # PostgreSQL alone is missing: only `make mlflow-server` (and its test) need it
    cat >&2 <<MSG
note: PostgreSQL is not installed; \`make mlflow-server\` needs it (its test is skipped). On Debian/Ubuntu:

    sudo apt-get update && sudo apt-get install -y $POSTGRES_PACKAGES
MSG
    exit 0
fi
cat >&2 <<MSG
cbet-pipeline needs EGL/OSMesa libraries to render MuJoCo cameras headless, and they are missing
(PostgreSQL, for the shared MLflow server, is optional). Install them with your system's
package manager, for example on Debian/Ubuntu:

    sudo apt-get update && sudo apt-get install -y $PACKAGES

then run the command again.
MSG
exit 1
