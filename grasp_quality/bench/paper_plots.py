"""Draw the figures of the paper benchmark: Fig. 2 (time against m), Fig. 3, Fig. 5."""

import math
from pathlib import Path
from typing import Any, Dict, List

import numpy as np

from .paper_measure import LABELS


def _pyplot():
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def plot_fig2(fig2: Dict[str, Any], out: Path) -> List[str]:
    """Plot run time against m, one PNG per case (per-grasp path and batched engine)."""
    plt = _pyplot()
    if plt is None:
        return []
    written = []
    styles = {'p3': ('o', 'C0'), 'p4': ('s', 'C1'), 'ray_shooting': ('^', 'C2')}
    for friction, tag, title in ((0.5, 'fig2a_mu05', '(a) force closure, mu = 0.5'),
                                 (0.3, 'fig2b_mu03', '(b) not force closure, mu = 0.3')):
        figure, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
        for method, (marker, colour) in styles.items():
            rows = [r for r in fig2['rows'] if r['mu'] == friction and r['method'] == method]
            m = [r['m'] for r in rows]
            left.plot(m, [r['reference_us'] / 1e3 for r in rows], marker=marker,
                      color=colour, label=LABELS[method])
            right.plot(m, [r['batched_us'] for r in rows], marker=marker, color=colour,
                       label=f'{LABELS[method]}, in a batch')
            right.plot(m, [r['single_fast_us'] for r in rows], marker=marker, color=colour,
                       linestyle='--', markerfacecolor='none',
                       label=f'{LABELS[method]}, one call')
        left.set_title('per-grasp path (scipy linprog per LP)', fontsize=9)
        left.set_ylabel('time per grasp [ms]')
        right.set_title('batched engine (compiled simplex)', fontsize=9)
        right.set_ylabel('time per grasp [us]')
        right.set_yscale('log')
        for axes in (left, right):
            axes.set_xlabel('cone sides m')
            axes.grid(True, which='both', alpha=0.3)
        left.legend(fontsize=7)
        right.legend(fontsize=6, ncol=2)
        figure.suptitle(f'Fig. 2 {title}: 4-contact example of Liu [13]', fontsize=10)
        figure.tight_layout()
        path = out / f'{tag}.png'
        figure.savefig(path, dpi=90)
        plt.close(figure)
        written.append(path.name)
    return written


def plot_fig3(fig3: Dict[str, Any], out: Path) -> List[str]:
    """Scatter epsilon against Q_P3 for the force-closure grasps of Fig. 3."""
    plt = _pyplot()
    if plt is None:
        return []
    data = fig3['data']
    closure = data['verdicts']['fast']['exact']
    figure, axes = plt.subplots(figsize=(5.5, 4))
    axes.scatter(data['values']['p3'][closure], data['values']['epsilon'][closure], s=8,
                 alpha=0.6)
    axes.set_xscale('log')
    axes.set_xlabel('Q_P3 (Alg. 1; lower is better)')
    axes.set_ylabel('epsilon (largest L1 ball, qhull)')
    axes.set_title(f"{int(closure.sum())} force-closure grasps of {data['grasps']}; "
                   f"Spearman rho = {fig3['spearman_rho']:.3f}", fontsize=9)
    axes.grid(True, which='both', alpha=0.3)
    figure.tight_layout()
    path = out / 'fig3_qp3_epsilon.png'
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return [path.name]


def _cone_lines(point: np.ndarray, normal: np.ndarray, friction: float, edges: int,
                length: float) -> List[np.ndarray]:
    """Edges and rim of a friction cone drawn outside the object (apex at the contact)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, normal)
    x /= np.linalg.norm(x)
    y = np.cross(normal, x)
    angle = 2.0 * math.pi * np.arange(edges + 1) / edges
    rim = point + length * (normal + friction * (np.cos(angle)[:, None] * x
                                                 + np.sin(angle)[:, None] * y)) / math.hypot(
        1.0, friction)
    return [np.stack([point, r]) for r in rim[:-1]] + [rim]


def plot_fig5(table1: Dict[str, Any], good: List[Dict[str, Any]], out: Path) -> List[str]:
    """Draw the best grasp (by Q_P3) on each object: object, hand, contacts, normals, cones."""
    plt = _pyplot()
    if plt is None:
        return []
    figure = plt.figure(figsize=(12, 7.6))
    hand = table1['hand']
    for panel, (item, row) in enumerate(zip(table1['objects'], good)):
        axes = figure.add_subplot(2, 3, panel + 1, projection='3d')
        surface = item['surface']
        for line in surface.wireframe():
            axes.plot(line[:, 0], line[:, 1], line[:, 2], color='0.6', linewidth=0.5)
        extent = [surface.bounding_radius]
        if row['best']:
            best = row['best'][0]
            grasp = item['grasps'][best['index']]
            size = 0.3 * surface.bounding_radius
            for finger in grasp.finger_polylines(hand):
                axes.plot(finger[:, 0], finger[:, 1], finger[:, 2], color='C0', linewidth=2)
                extent.append(float(np.abs(finger).max()))
            frame = grasp.palm_frame
            angle = np.linspace(0.0, 2.0 * math.pi, 41)
            rim = grasp.palm_centre + hand.palm_radius * (
                np.cos(angle)[:, None] * frame[0] + np.sin(angle)[:, None] * frame[1])
            axes.plot(rim[:, 0], rim[:, 1], rim[:, 2], color='C0', linewidth=1)
            extent.append(float(np.abs(rim).max()))
            for point, normal in zip(grasp.points, grasp.normals):
                for line in _cone_lines(point, normal, 1.0, 12, size):
                    axes.plot(line[:, 0], line[:, 1], line[:, 2], color='C1', linewidth=0.6)
                tip = point + size * 1.3 * normal
                axes.plot([point[0], tip[0]], [point[1], tip[1]], [point[2], tip[2]],
                          color='C3', linewidth=1.2)
            axes.scatter(grasp.points[:, 0], grasp.points[:, 1], grasp.points[:, 2],
                         color='C3', s=18, depthshade=False)
            title = (f"{surface.name}: n = {best['n']}, Q_P3 = {best['q_p3']:.3f}, "
                     f"eps = {best['epsilon']:.3f}")
        else:
            title = f'{surface.name}: no force-closure grasp'
        half = 1.05 * max(extent)
        axes.set_xlim(-half, half)
        axes.set_ylim(-half, half)
        axes.set_zlim(-half, half)
        axes.set_box_aspect((1, 1, 1))
        axes.set_title(title, fontsize=8)
        axes.tick_params(labelsize=5)
    figure.suptitle('Fig. 5: best grasp by Q_P3 on each object (mu = 1.0, m = 12): hand '
                    '(blue), contacts and outward normals (red), friction cones (orange)',
                    fontsize=9)
    figure.tight_layout()
    path = out / 'fig5_best_grasps.png'
    figure.savefig(path, dpi=80)
    plt.close(figure)
    return [path.name]
