# shellcheck shell=bash
# Sourced helper: set up (idempotently) and activate the project's .venv.
#
#   . scripts/_env.sh
#
# Creates .venv in the checkout root with the first Python 3.10-3.13 found,
# installs requirements.txt only when it changed since the last install,
# compiles the checkout's kernels (numba's JIT cache and the extension of
# model/ahead.py) when their sources changed, reinstalls
# this package when its files changed (the installed copy adopts that cache)
# and exports
# AMENT_PREFIX_PATH, PATH, PYTHONNOUSERSITE and ROS_DISTRO (jazzy, unless set).
# Leaves the cwd unchanged.

_bike_env() {
    local root venv py cand stamp want
    root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)" || return 1
    venv="$root/.venv"
    export PYTHONNOUSERSITE=1

    if ! { [ -x "$venv/bin/python" ] && "$venv/bin/python" -c '' 2>/dev/null; }; then
        py=""
        for cand in python3.13 python3.12 python3.11 python3.10 python3; do
            # Run it: a pyenv shim exists even when its version is not selected.
            if command -v "$cand" >/dev/null 2>&1 && "$cand" -c \
                'import sys; sys.exit(not (3, 10) <= sys.version_info[:2] <= (3, 13))' \
                >/dev/null 2>&1; then
                py="$cand"
                break
            fi
        done
        if [ -z "$py" ]; then
            echo "scripts/_env.sh: error: no working Python 3.10-3.13 found" \
                "(tried python3.13 python3.12 python3.11 python3.10 python3)" >&2
            return 1
        fi
        echo "scripts/_env.sh: creating .venv with $py ($(command -v "$py"))" >&2
        rm -rf "$venv"
        "$py" -m venv "$venv" || return 1
    fi

    stamp="$venv/.requirements.sha256"
    want="$(cd "$root" && sha256sum requirements.txt)" || return 1
    if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
        echo "scripts/_env.sh: installing requirements.txt into .venv" >&2
        rm -f "$stamp"
        "$venv/bin/python" -m pip install --quiet -r "$root/requirements.txt" || return 1
        printf '%s\n' "$want" > "$stamp"
    fi

    # The package's files, by content: the stamps below follow them.
    local package
    package="$(cd "$root" && find bike_lean_ros config resource setup.py setup.cfg package.xml \
        -type f ! -path '*/__pycache__/*' -print0 | sort -z | xargs -0 sha256sum \
        | sha256sum)" || return 1

    # The tests start nodes from the checkout (its modules come first on their path): warm
    # the checkout's own numba cache, when its sources or their times changed since (as
    # numba's cache index tells staleness) or the cache is gone; a second saved each time.
    local kernels=(kernels holonomic dop853 _generated_eom batch) name
    stamp="$venv/.checkout-kernels"
    want="$package"
    for name in "${kernels[@]}"; do
        want="$want $(stat -c '%Y %s' "$root/bike_lean_ros/model/$name.py" 2>/dev/null)"
        compgen -G "$root/bike_lean_ros/model/__pycache__/$name.*.nbi" >/dev/null \
            || want="$want no-cache"
    done
    # The kernels compiled ahead of time (or the note that they could not be).
    [ -f "$root/bike_lean_ros/model/__pycache__/_plant_kernels.json" ] || want="$want no-ahead"
    if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
        rm -f "$stamp"
        # Kernel sources whose content changed (a pull, a merge, a regenerated model): their
        # numba cache goes first. Seen: a cache of the equations before a regeneration that
        # added parameters was taken for the new ones (a ValueError in the pitch's solve).
        local sources
        sources="$(cd "$root/bike_lean_ros/model" && sha256sum "${kernels[@]/%/.py}" \
            2>/dev/null)"
        if [ "$(cat "$venv/.kernel-sources" 2>/dev/null)" != "$sources" ]; then
            for name in "${kernels[@]}"; do
                rm -f "$root/bike_lean_ros/model/__pycache__/$name".*.nb[ic]
            done
            printf '%s\n' "$sources" > "$venv/.kernel-sources"
        fi
        (cd "$root" && AMENT_PREFIX_PATH="$venv" "$venv/bin/python" \
            -m bike_lean_ros.model.warm_up) >&2 || return 1
        printf '%s\n' "$want" > "$stamp"
    fi

    # Reinstall this package only when its files changed (or it is missing). A reinstall
    # gives the modules new times, which numba takes for new sources: the installed copy
    # adopts the checkout's cache just warmed (the same sources) instead of compiling the
    # kernels again, here, once, rather than in the first node that starts.
    stamp="$venv/.package.sha256"
    want="$package"
    # Installed means its metadata and console script are there (an uninstall can leave
    # the directory behind, with numba's cache in it, which still imports).
    if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ] || [ ! -x "$venv/bin/bike-lean" ] \
        || ! (cd / && "$venv/bin/python" -c \
            'import importlib.metadata as m; m.distribution("bike_lean_ros")' 2>/dev/null); then
        rm -f "$stamp"
        # Stale files in build/ would otherwise end up in the wheel.
        rm -rf "$root/build"
        (cd "$root" && "$venv/bin/python" -m pip install --no-deps --no-build-isolation \
            --force-reinstall --quiet .) || return 1
        (cd / && AMENT_PREFIX_PATH="$venv" "$venv/bin/python" -m bike_lean_ros.model.warm_up \
            --cache-from "$root/bike_lean_ros/model") >&2 || return 1
        printf '%s\n' "$want" > "$stamp"
    fi

    export AMENT_PREFIX_PATH="$venv"
    export VIRTUAL_ENV="$venv"
    # What a sourced ROS setup script sets; the pip wheels are Jazzy's.
    export ROS_DISTRO="${ROS_DISTRO:-jazzy}"
    case ":$PATH:" in
        "$venv/bin:"*) ;;
        *) export PATH="$venv/bin:$PATH" ;;
    esac
}

_bike_env
_bike_env_rc=$?
unset -f _bike_env
if [ "$_bike_env_rc" -ne 0 ]; then
    unset _bike_env_rc
    echo "scripts/_env.sh: environment setup failed" >&2
    return 1 2>/dev/null || exit 1
fi
unset _bike_env_rc
