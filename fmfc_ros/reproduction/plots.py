"""Figures like the paper's: tracking errors, desired angles, thrust (Figure 9), fuzzy
gains (Figure 10) and 3D / top-view paths (Figure 11), one run or several overlaid.

Each function takes ``(label, series)`` pairs, where ``series`` maps the engine's column
names (``t_s``, ``x_m``, ``x_ref_m``, ..., ``kp_x``) to arrays; runs read back from bags
use the same names.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

Run = tuple[str, Mapping[str, np.ndarray]]


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_tracking(runs: Sequence[Run], path: str | Path, title: str = '') -> Path:
    """Figure 9 analogue: e_x, e_y, e_z, desired pitch and roll, thrust; with a fourth row
    of fuzzy gains (Figure 10) when the runs carry them."""
    plt = _pyplot()
    with_gains = any('kp_x' in s for _, s in runs)
    rows = 4 if with_gains else 3
    fig, axes = plt.subplots(rows, 2, figsize=(11, 2.7 * rows), sharex=True)
    panels = [('x_m', 'x_ref_m', 'e_x (m)'), ('y_m', 'y_ref_m', 'e_y (m)'),
              ('z_m', 'z_ref_m', 'e_z (m)')]
    for label, s in runs:
        t = s['t_s']
        for ax, (pos, ref, name) in zip(axes[:, 0], panels):
            ax.plot(t, s[pos] - s[ref], label=label, lw=1)
            ax.set_ylabel(name)
        axes[0, 1].plot(t, np.degrees(s['pitch_des_rad']), label=label, lw=1)
        axes[1, 1].plot(t, np.degrees(s['roll_des_rad']), label=label, lw=1)
        axes[2, 1].plot(t, s['thrust_n'], label=label, lw=1)
        if with_gains and 'kp_x' in s:
            for axis, style in zip('xyz', ('-', '--', ':')):
                axes[3, 0].plot(t, s[f'kp_{axis}'], style, label=f'{label} kp_{axis}', lw=1)
                axes[3, 1].plot(t, s[f'kd_{axis}'], style, label=f'{label} kd_{axis}', lw=1)
    if with_gains:
        axes[3, 0].set_ylabel('kp')
        axes[3, 1].set_ylabel('kd')
        axes[3, 0].legend(fontsize=6, ncol=3)
    axes[0, 1].set_ylabel('theta_des (deg)')
    axes[1, 1].set_ylabel('phi_des (deg)')
    axes[2, 1].set_ylabel('thrust u1 (N)')
    for ax in axes[-1]:
        ax.set_xlabel('t (s)')
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title or 'Tracking errors, desired angles and thrust')
    fig.tight_layout()
    return _save(fig, path)


def plot_gains(runs: Sequence[Run], path: str | Path, title: str = '') -> Path:
    """Figure 10 analogue: kp and kd per axis over time (runs without gains are skipped)."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for label, s in runs:
        if 'kp_x' not in s:
            continue
        for j, axis in enumerate('xyz'):
            axes[0, j].plot(s['t_s'], s[f'kp_{axis}'], label=label, lw=1)
            axes[1, j].plot(s['t_s'], s[f'kd_{axis}'], label=label, lw=1)
    for j, axis in enumerate('xyz'):
        axes[0, j].set_title(f'{axis} axis')
        axes[0, j].set_ylabel('kp')
        axes[1, j].set_ylabel('kd')
        axes[1, j].set_xlabel('t (s)')
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title or 'Controller gains')
    fig.tight_layout()
    return _save(fig, path)


def plot_paths(runs: Sequence[Run], path: str | Path, title: str = '') -> Path:
    """Figure 11 analogue: 3D path and top view against the reference."""
    plt = _pyplot()
    fig = plt.figure(figsize=(12, 5.5))
    ax3 = fig.add_subplot(1, 2, 1, projection='3d')
    ax2 = fig.add_subplot(1, 2, 2)
    if runs:
        ref = runs[0][1]
        ax3.plot(ref['x_ref_m'], ref['y_ref_m'], ref['z_ref_m'], 'k--', lw=1, label='reference')
        ax2.plot(ref['x_ref_m'], ref['y_ref_m'], 'k--', lw=1, label='reference')
    for label, s in runs:
        ax3.plot(s['x_m'], s['y_m'], s['z_m'], lw=1, label=label)
        ax2.plot(s['x_m'], s['y_m'], lw=1, label=label)
    ax3.set_xlabel('x (m)')
    ax3.set_ylabel('y (m)')
    ax3.set_zlabel('z (m)')
    ax2.set_xlabel('x (m)')
    ax2.set_ylabel('y (m)')
    ax2.set_aspect('equal', adjustable='datalim')
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle(title or 'Path')
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path
