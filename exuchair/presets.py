"""Built-in parameter presets: named override tables usable wherever a parameter file is.

``--params paper`` (``ocp.solve``, ``exuchair.describe``, ``exuchair.demo``), ``--preset paper``
(``ocp.study``) and ``preset = "paper"`` in a study grid resolve through
``exuchair.params.preset_params``: the preset's ``common`` table over the defaults, then the
configuration (paper Fig. 2), then the preset's table for that configuration. The tables use
the keys of a parameter file. Plain data, no imports, so that exuchair.params can read it.

``paper``: the values the published tables were computed with, read from the authors' public
MATLAB code (github.com/arturvito/Lever-Propelled-Wheelchair-Optimal-Control: condition.m,
main.m, propulsion.m, recovery.m; issue 13 lists them). Where they differ from the paper's
text, which our defaults follow:

- user 80 kg (text: 70 kg), 1.70 m; arm segments, both sides together: upper arm 4.16 kg,
  0.3196 m, CoM 0.1393 m from the shoulder, 0.07068 kg m^2; forearm 3.2456 kg, elbow to the
  hand on the lever 0.2465 m, CoM 0.1060 m from the elbow, 0.0536 kg m^2 (inertias about the
  CoM). The rest of the body rides with the 6 kg frame; rear wheels 6 kg, 0.27908 kg m^2.
- lever 1.2 kg lumped at the hand plus 0.064 kg m^2 (a 0.8 m rod, m l^2 / 12), nothing at
  the pivot; A0 keeps its massless lever (configuration()).
- group C pivot 0.30 m forward of the shoulder, i.e. 0.25 m forward of the axle (text: 0.3 m
  forward of the axle).
- deactivation time constant 30 ms (text: 40 ms).
- lever range: the EMA grid's range minus 3 deg at each end; lever speed within +-300 deg/s;
  propulsion 0.02..1.5 s; recovery up to 1.5 s (text: 0.1..3 s for each phase).
- wheel radius 0.3048 m inside the equations of motion, 0.30 m in the kinematic constraints.

Found beyond the issue's list, with its evidence: the published A0 EMA table was built for a
hand 0.30 m from the pivot while its OCP put the hand at R_hr = 0.28 m. The lever range of
configs/config_1.mat (r_OS 48.537..90.533 deg) is that of our four-bar with L = 0.30 m to
0.001 deg (with 0.28 m: 3.6 deg off at one end), and every published A0 cycle spans exactly that
range minus 3 deg; B and C tables match their own L to 0.002 deg (tests/test_presets.py).
"""

from __future__ import annotations

PAPER_COMMON: dict = {
    "user": {
        "height": 1.70,
        "mass": 80.0,
        "upper_arm": {"mass": 4.16, "length": 0.3196, "com": 0.1393, "inertia": 0.07068},
        "forearm": {"mass": 3.2456, "length": 0.2465, "com": 0.1060, "inertia": 0.0536},
    },
    "chair": {"wheel_inertia": 0.27908, "wheel_radius_eom": 0.3048},
    "lever": {"mass": 0.0, "inertia": 0.0, "com": 0.0, "hand_mass": 1.2, "hand_inertia": 0.064},
    "activation": {"t_deact": 0.030},
    "bounds": {"lever_inset_deg": 3.0, "lever_speed_max_deg": 300.0, "propulsion_min": 0.02,
               "propulsion_max": 1.5, "recovery_max": 1.5},
}
PAPER_BY_CONFIG: dict[str, dict] = {c: {"lever": {"pivot_x": 0.25}} for c in ("C1", "C2", "C3")}
PAPER_BY_CONFIG["A0"] = {"lever": {"ema_hand": 0.30}}

# name -> (table over the defaults, tables per configuration over configuration())
PRESETS: dict[str, tuple[dict, dict[str, dict]]] = {"paper": (PAPER_COMMON, PAPER_BY_CONFIG)}
