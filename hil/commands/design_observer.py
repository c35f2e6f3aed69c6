"""``hil design-observer``: robust observer gains from the identified model and the uncertainty ranges."""
from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

from hil.core.config import load_bench_config
from hil.core.observer_design_setup import design_all_gears, luenberger_designs, write_designs
from hil.core.tcu_assembly import load_tcu_actuator_model
from tcu_design.observer_bounds import ultimate_bounds

DESIGN_FILE = "observer.yaml"


def run_design(args) -> int:
    cfg = load_bench_config(args.config)
    if args.model:
        cfg = replace(cfg, actuator_model_file=args.model)
    model = load_tcu_actuator_model(cfg)
    designs = design_all_gears(cfg, model)
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, DESIGN_FILE)
    write_designs(path, designs, cfg, luenberger_designs(cfg, model))
    b1, b2, a1, a2, d = model.continuous(cfg.observer.model)
    print(f"actuator ({cfg.observer.model}): G(s) = ({b1:.4g} s + {b2:.4g}) / (s^2 + {a1:.4g} s + {a2:.4g}) + {d:.3g}")
    for gear, des in designs.items():
        eig = np.sort_complex(np.asarray(des.eigenvalues))
        bounds = ultimate_bounds(des)
        print(f"gear {gear}: alpha {des.alpha_per_s:.3f} 1/s, beta {des.beta_radps2_per_bar:.2f} rad/s^2/bar, "
              f"rho {des.rho_radps2:.1f} rad/s^2, eta {des.eta:.4g}, eps {des.eps_radps:.4g} rad/s, "
              f"{cfg.observer.robust_design} P, K = [{', '.join(f'{k:.4g}' for k in des.sliding_gain)}]")
        print(f"        L = [{', '.join(f'{x:.4g}' for x in des.gain_l)}], eig(A-LC) = "
              f"[{', '.join(f'{e.real:.2f}{e.imag:+.2f}j' for e in eig)}]")
        print(f"        guaranteed bound: {bounds}")
    print(f"design written to {path}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    p.add_argument("--model", help="identified model file (default: the config's actuator_model_file)")
    p.add_argument("--out", default=".", help="directory for observer.yaml")
    p.set_defaults(func=run_design)
