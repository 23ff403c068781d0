"""A small shaft configuration for docs, doctests and tests."""
from __future__ import annotations


def small_shaft_example(offset: float = 0.0, cross: float = 0.0) -> dict:
    """Configuration of a 2 m steel shaft on two bearings (no propeller, no motor).

    The stern bearing (at x = 0.5 m) acts laterally, the intermediate one
    (x = 1.5 m) in all three translations. ``offset`` moves the stern
    bearing's spring point off its node, along y (m); ``cross`` adds a
    symmetric y-z cross stiffness to it (N/m), which makes it a full 6x6
    ``matrix``.

    Returns
    -------
    dict
        A configuration for :func:`~hybridfbsm.shaftline.build` and
        :func:`~hybridfbsm.shaftline.connectors`.

    Examples
    --------
    >>> from hybridfbsm import shaftline
    >>> cfg = shaftline.small_shaft_example(offset=0.07, cross=2e6)
    >>> model = shaftline.build(cfg, bearings="grounded")
    >>> model.n_dof
    54
    >>> stern, inter = shaftline.connectors(cfg)
    >>> stern.directions, [round(float(x), 3) for x in stern.offset], inter.directions
    (('Y', 'Z'), [0.0, 0.07, 0.0], ('X', 'Y', 'Z'))
    """
    stern = {"name": "stern_bearing", "damping": {"y": 200.0, "z": 200.0}}
    if cross or offset:
        K = [[0.0] * 6 for _ in range(6)]
        K[1][1] = K[2][2] = 1.1e7
        K[1][2] = K[2][1] = float(cross)
        stern["matrix"] = K
        stern["position"] = [0.5, float(offset), 0.0]
    else:
        stern["stiffness"] = {"y": 1.1e7, "z": 1.1e7}
    return {
        "model": {"name": "small shaft example"},
        "shaft": {"length": 2.0, "diameter": 0.1, "density": 7850.0, "youngs_modulus": 2.1e11,
                  "poisson_ratio": 0.3, "n_elements": 8},
        "layout": {"propeller": 0.0, "propeller_to_stern": 0.5, "stern_to_intermediate": 1.0},
        "bearing": [stern, {"name": "intermediate_bearing", "stiffness": {"x": 5e7, "y": 8.2e6, "z": 8.2e6},
                            "damping": {"x": 500.0, "y": 100.0, "z": 100.0}}],
    }
