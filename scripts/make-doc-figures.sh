#!/usr/bin/env bash
# Regenerate the figures in docs/figures from the code in this repository.
# Usage (from the repository root, with uneven installed):
#   bash scripts/make-doc-figures.sh            # every figure
#   bash scripts/make-doc-figures.sh eq18 ...   # only the named groups: paper validate sweep bound eq18 viewer animations
#                                               #   compare real disturbances spatial viewer3d
set -euo pipefail
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
fig=docs/figures
mkdir -p "$fig"

paper() {
  uneven reproduce --out "$out/paper" --quiet
  for s in rotating-surface jointed-toe; do
    cp "$out/paper/$s/figure.png" "$fig/$s-figure.png"
    cp "$out/paper/$s/snapshots.png" "$fig/$s-snapshots.png"
  done
}

validate() {
  for s in rotating-surface jointed-toe; do
    uneven validate "$s" --out "$out/validate-$s" --quiet
    cp "$out/validate-$s/validation.png" "$fig/validation-$s.png"
  done
}

sweep() {
  uneven sweep rotating-surface --param 'robot_options.torque_limits[0,1]=4:40:10' \
    --param 'initial.phi_deg=90.2:92.6:13' --out "$out/tilt-vs-limit" --quiet
  cp "$out/tilt-vs-limit/map.png" "$fig/sweep-tilt-vs-torque-limit.png"
}

# docs/guide/bound.md, "How far could any controller get?": the recoverable set at 10 N m (uneven bound, the ocp
# extra) with the paper's controller and mpc on the same map
bound() {
  local limits='robot_options.torque_limits=[10.0,10.0,inf]'
  uneven sweep rotating-surface --param 'initial.phi_deg=90.25:97:28' --set "$limits" --out "$out/tilt10-paper" --quiet
  uneven sweep examples/rotating-surface-mpc.toml --param 'initial.phi_deg=90.25:92.5:10' --set "$limits" \
    --out "$out/tilt10-mpc" --quiet
  uneven bound rotating-surface --param 'initial.phi_deg=90.25:97:28' --set "$limits" --out "$out/tilt10-bound" \
    --against paper="$out/tilt10-paper" --against mpc="$out/tilt10-mpc" --quiet
  cp "$out/tilt10-bound/bound.png" "$fig/bound-tilt-10Nm.png"
}

# docs/method.md, "Eq. 18": the printed eq. 18 (controller.sign=paper) against the corrected one
# on the jointed toe. The command line equivalent of the printed run is
#   uneven run jointed-toe --set controller.sign=paper --out DIR
# (it stops as `fell`, exit code 1); the figure also runs it with the fall criteria off, to the NaN.
eq18() {
  MPLBACKEND=Agg python - "$fig/eq18-printed-vs-corrected.png" <<'PY'
import sys

import matplotlib.pyplot as plt
import numpy as np

import uneven

printed = ["controller.sign=paper"]
runs = {
    "corrected eq. 18 (default)": uneven.run("jointed-toe", raise_on_failure=False),
    "printed eq. 18 (controller.sign=paper)": uneven.run("jointed-toe", overrides=printed, raise_on_failure=False),
    "printed eq. 18, fall criteria off": uneven.run(
        "jointed-toe", overrides=[*printed, "failure.enabled=false"], raise_on_failure=False
    ),
}
fig, (ax_x, ax_phi) = plt.subplots(2, 1, figsize=(7.5, 5.5), sharex=True, constrained_layout=True)
styles = [("tab:blue", "-", 2.5), ("tab:red", "-", 2.5), ("tab:red", ":", 1.2)]
for (label, result), (colour, ls, lw) in zip(runs.items(), styles, strict=True):
    traj = result.trajectory
    end = "ran to 3 s" if traj.complete else f"stopped at t = {traj.t[-1]:.3f} s ({traj.failure['reason']})"
    ax_x.plot(traj.t, 100 * traj.com_x, color=colour, ls=ls, lw=lw, label=f"{label}: {end}")
    ax_phi.plot(traj.t, np.degrees(traj.phi), color=colour, ls=ls, lw=lw)
    if not traj.complete:
        ax_x.plot(traj.t[-1], 100 * traj.com_x[-1], "x", color=colour, ms=8, mew=2)
    for event in traj.events:
        for ax in (ax_x, ax_phi):
            ax.axvline(event.time, color=colour, ls="--", lw=0.8)
ax_x.axhline(0.0, color="0.5", lw=0.8)
ax_x.set_ylabel("CoM x_g - x_gd [cm]")
ax_phi.legend(*ax_x.get_legend_handles_labels(), loc="lower right", fontsize=8)
ax_phi.set_ylabel("foot angle phi [deg]")
ax_phi.set_xlabel("t [s] (dashed: heel strike; x: where the run stopped)")
fig.suptitle("jointed-toe: printed vs corrected eq. 18 (pinocchio plant)")
fig.savefig(sys.argv[1], dpi=110)
for label, result in runs.items():
    traj = result.trajectory
    far = np.flatnonzero(np.abs(traj.com_x) > 0.1)
    print(
        f"{label}: heel strike at {[round(e.time, 4) for e in traj.events]} s, "
        f"|x_g| > 0.1 m first at {traj.t[far[0]] if far.size else None} s, "
        f"last sample {traj.t[-1]:.4f} s, stopped: {traj.failure}"
    )
PY
}

# docs/getting-started.md, "Viewer": a screenshot of animation.html in headless Chromium (Debian package `chromium`)
viewer() {
  uneven run jointed-toe --out "$out/viewer" --quiet >/dev/null
  chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
    --disable-component-update --disable-sync --hide-scrollbars --force-device-scale-factor=1 \
    --user-data-dir="$out/chromium-profile" --window-size=1180,720 \
    --screenshot="$fig/viewer-jointed-toe.png" "file://$(realpath "$out/viewer/animation.html")?t=0.9" 2>/dev/null
}

# docs/guide/controllers.md and docs/guide/disturbances.md: controller comparisons (uneven compare)
compare() {
  uneven compare rotating-surface --controllers inertial-coupling,inertial-coupling-qp,wbc-qp,joint-pd \
    --param 'robot_options.torque_limits[0,1]=4:40:7' --param 'initial.phi_deg=90.5:97:14' --origin 90 \
    --out "$out/compare-map" --quiet
  cp "$out/compare-map/compare.png" "$fig/compare-tilt-vs-torque-limit.png"
  uneven compare rotating-surface --controllers inertial-coupling,inertial-coupling-qp,wbc-qp,joint-pd \
    --param 'initial.phi_deg=90.25:97:28' --set 'robot_options.torque_limits=[10.0,10.0,10.0]' --origin 90 \
    --out "$out/compare-basin10" --quiet
  cp "$out/compare-basin10/compare.png" "$fig/compare-basin-10Nm.png"
  uneven compare jointed-toe --controllers com-knee,inertial-coupling-qp,wbc-qp \
    --param 'robot_options.torque_limits[0,1,2]=1:5:5' --param 'initial.phi_deg=100:118:10' --origin 120 \
    --out "$out/compare-toe" --quiet
  cp "$out/compare-toe/compare.png" "$fig/compare-jointed-toe.png"
}

# docs/getting-started.md: GIF animations of both paper scenarios (uneven animate)
animations() {
  for s in rotating-surface jointed-toe; do
    uneven run "$s" --out "$out/anim-$s" --quiet >/dev/null
    uneven animate "$out/anim-$s" --format gif --fps 15 --out "$fig/$s-animation.gif" --overwrite
  done
}

# docs/guide/real-robots.md: Talos and Romeo on the rotating surface (needs the robots extra)
real() {
  uneven real-robots --out "$out/real" --quiet
  for s in talos-rotating-surface romeo-rotating-surface; do
    cp "$out/real/$s/figure.png" "$fig/$s-figure.png"
    cp "$out/real/$s/snapshots.png" "$fig/$s-snapshots.png"
  done
}

# docs/guide/disturbances.md: the three built-in disturbance scenarios, the push and deck maps and the comparisons
# of every controller (pushes and support motion run on the Python engine until the compiled one applies them)
disturbances() {
  for s in push-recovery moving-floor tilting-deck; do
    uneven run "$s" --out "$out/run-$s" --quiet >/dev/null
    cp "$out/run-$s/figure.png" "$fig/$s-figure.png"
  done
  nice uneven sweep push-recovery --param 'disturbance[0].along=0:0.145:6' --param 'disturbance[0].impulse_x=-1.2:1.2:25' \
    --metric status --out "$out/push-map" --quiet
  cp "$out/push-map/map.png" "$fig/sweep-push-impulse-vs-height.png"
  nice uneven sweep tilting-deck --param 'disturbance[0].frequency=0.25:2:8' --param 'disturbance[0].amplitude=-20:20:17' \
    --set 'robot_options.torque_limits=[3.0,3.0,3.0]' --metric status --out "$out/deck-map" --quiet
  cp "$out/deck-map/map.png" "$fig/sweep-deck-tilt-amplitude-vs-frequency.png"
  nice uneven compare push-recovery --controllers all --param 'disturbance[0].impulse_x=-1.2:1.2:13' \
    --out "$out/push-compare" --quiet
  cp "$out/push-compare/compare.png" "$fig/compare-push-impulse.png"
  nice uneven compare tilting-deck --controllers all --param 'disturbance[0].amplitude=-30:30:13' \
    --set 'robot_options.torque_limits=[3.0,3.0,3.0]' --criterion completed --out "$out/deck-compare" --quiet
  cp "$out/deck-compare/compare.png" "$fig/compare-deck-tilt.png"
}

# README, "Whole robots in 3D": the spatial built-ins on the Python engine (a few minutes each)
spatial() {
  for s in talos-seesaw talos-toes; do
    nice uneven run "$s" --out "$out/spatial-$s" --quiet
    cp "$out/spatial-$s/figure.png" "$fig/$s-figure.png"
  done
}

# README and docs/guide/spatial.md: the 3D viewer's screenshot (talos-seesaw, headless Chromium) and the viewer's
# size for every built-in spatial scenario (printed as the Markdown table the pages show)
viewer3d() {
  nice python scripts/viewer3d-figures.py --out "$out/viewer3d"
}

groups=("$@")
[ ${#groups[@]} -eq 0 ] && groups=(paper validate sweep bound eq18 viewer animations compare real disturbances spatial viewer3d)
for g in "${groups[@]}"; do
  case "$g" in
    paper | validate | sweep | bound | eq18 | viewer | animations | compare | real | disturbances | spatial | viewer3d) "$g" ;;
    *) echo "make-doc-figures.sh: unknown group '$g' (valid: paper validate sweep bound eq18 viewer animations compare real disturbances spatial viewer3d)" >&2; exit 2 ;;
  esac
done
