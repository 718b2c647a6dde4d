"""Export a discrete controller as dependency-free C99 (header and source).

The generated code runs exactly the law of :class:`core.output_feedback.discrete.SampledLaw`:

    u   = Cc xi + Dc y            (the force computed from y[k])
    u_a = clamp(u, -MAX, MAX)     (saturation at max_force_n)
    xi  = Ac xi + Bc y + Bu (u_a - u)

and returns ``u_a``. The ECU writes it to the actuator ``DELAY_SAMPLES``
samples after ``y`` was sampled (the design's computation delay), and
samples ``y[k]`` before it writes the force of that tick. A static gain
(state feedback ``u = -K x``, or static output feedback ``u = -F y``) has
no states; a state-feedback export reads the full state as its
measurements. A continuous dynamic controller must be discretised first
(:func:`core.output_feedback.discrete.design_discrete`).

Only ``<stddef.h>`` is included (for ``size_t``); no allocation, no libm.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from core.exports.description import (
    DesignDescription,
    ExportError,
    build_measurement,
    description_model,
    identifier,
)

__all__ = ["c_sources"]

Array = npt.NDArray[np.float64]


def _num(x: float) -> str:
    if not math.isfinite(x):
        raise ExportError(f"C export: a controller entry is not finite ({x!r})")
    s = format(float(x), ".17g")
    return s if any(ch in s for ch in ".eE") else s + ".0"


def _vec(v: Array) -> str:
    return "{" + ", ".join(_num(x) for x in np.asarray(v, dtype=float).ravel()) + "}"


def _mat(M: Array) -> str:
    rows = ",\n    ".join(_vec(r) for r in np.atleast_2d(M))
    return "{\n    " + rows + "\n}"


def _law(
    desc: DesignDescription,
) -> tuple[Array, Array, Array, Array, Array, float, int, list[str]]:
    model = description_model(desc)
    c = desc.controller
    if c.kind == "state_feedback":
        assert c.K is not None
        n = model.n_states
        return (
            np.zeros((0, 0)),
            np.zeros((0, n)),
            np.zeros((1, 0)),
            -np.atleast_2d(c.K),
            np.zeros((0, 1)),
            desc.scenario.grid.dt_s,
            0,
            [f"state {s}" for s in model.state_names],
        )
    meas = build_measurement(desc, model)
    assert meas is not None
    Ac, Bc, Cc, Dc = c.law()
    if c.kind == "continuous" and Ac.shape[0] > 0:
        raise ExportError(
            "C export needs a discrete controller: discretise this continuous one "
            "(core.output_feedback.discrete.design_discrete) and export that"
        )
    Bu = np.zeros((Ac.shape[0], 1)) if c.Bu is None else c.Bu
    dt = c.dt if c.dt is not None else desc.scenario.grid.dt_s
    return Ac, Bc, Cc, Dc, Bu, float(dt), int(c.delay_samples), list(meas.names)


def c_sources(desc: DesignDescription) -> dict[str, str]:
    """The C99 header and source of a design's discrete controller.

    Returns
    -------
    dict
        ``{"<id>.h": header, "<id>.c": source}`` with ``<id>`` from
        :func:`core.exports.description.identifier`.

    Raises
    ------
    ExportError
        A continuous dynamic controller, or a non-finite entry.
    """
    Ac, Bc, Cc, Dc, Bu, dt, d, names = _law(desc)
    pre = identifier(desc.name)
    PRE = pre.upper()
    nc, p = Ac.shape[0], Dc.shape[1]
    guard = f"{PRE}_H"
    names_c = ", ".join('"' + n.replace('"', "'") + '"' for n in names)
    header = f"""/* {pre}.h: discrete controller "{desc.name}" exported by Suspension Studio.
 *
 * Vehicle: {desc.vehicle}. Method: {desc.controller.method or desc.controller.kind}.
 * Call {pre}_init() once, then {pre}_step() once per sample period
 * ({PRE}_SAMPLE_TIME_S s) with the measurements in the order of
 * {pre}_measurement_names (SI units). Write the returned force [N] to the
 * actuator {PRE}_DELAY_SAMPLES sample(s) after the measurements were taken;
 * sample the sensors before writing the force of the same tick.
 * Law: u = Cc x + Dc y; u_a = clamp(u, +-{PRE}_MAX_FORCE_N);
 *      x <- Ac x + Bc y + Bu (u_a - u); returns u_a.
 */
#ifndef {guard}
#define {guard}

#define {PRE}_N_STATES {nc}
#define {PRE}_N_MEASUREMENTS {p}
#define {PRE}_SAMPLE_TIME_S {_num(dt)}
#define {PRE}_DELAY_SAMPLES {d}
#define {PRE}_MAX_FORCE_N {_num(desc.max_force_n)}

/* Controller state (one element more than needed, so that it is never empty). */
typedef struct {{
    double x[{PRE}_N_STATES + 1];
}} {pre}_state;

extern const char *const {pre}_measurement_names[{PRE}_N_MEASUREMENTS];

/* Reset the controller to rest. */
void {pre}_init({pre}_state *s);

/* One sample: measurements y[{PRE}_N_MEASUREMENTS] -> saturated force [N]. */
double {pre}_step({pre}_state *s, const double y[{PRE}_N_MEASUREMENTS]);

#endif /* {guard} */
"""
    arrays = []
    if nc:
        arrays += [
            f"static const double AC[{nc}][{nc}] = {_mat(Ac)};",
            f"static const double BC[{nc}][{p}] = {_mat(Bc)};",
            f"static const double CC[{nc}] = {_vec(Cc)};",
            f"static const double BU[{nc}] = {_vec(Bu)};",
        ]
    arrays.append(f"static const double DC[{p}] = {_vec(Dc)};")
    body_states = (
        f"""    double xn[{PRE}_N_STATES];
    double u_y = 0.0;
    size_t i, j;
    for (i = 0; i < {PRE}_N_STATES; ++i) {{
        u += CC[i] * s->x[i];
    }}
    for (j = 0; j < {PRE}_N_MEASUREMENTS; ++j) {{
        u_y += DC[j] * y[j];
    }}
    u += u_y;
    ua = clamp(u);
    for (i = 0; i < {PRE}_N_STATES; ++i) {{
        double acc = 0.0;
        double acc_y = 0.0;
        for (j = 0; j < {PRE}_N_STATES; ++j) {{
            acc += AC[i][j] * s->x[j];
        }}
        for (j = 0; j < {PRE}_N_MEASUREMENTS; ++j) {{
            acc_y += BC[i][j] * y[j];
        }}
        xn[i] = acc + acc_y + BU[i] * (ua - u);
    }}
    for (i = 0; i < {PRE}_N_STATES; ++i) {{
        s->x[i] = xn[i];
    }}
    return ua;"""
        if nc
        else f"""    size_t j;
    (void)s;
    for (j = 0; j < {PRE}_N_MEASUREMENTS; ++j) {{
        u += DC[j] * y[j];
    }}
    ua = clamp(u);
    return ua;"""
    )
    source = f"""/* {pre}.c: see {pre}.h. Generated: edit the design, not this file. */
#include <stddef.h>

#include "{pre}.h"

{chr(10).join(arrays)}

const char *const {pre}_measurement_names[{PRE}_N_MEASUREMENTS] = {{{names_c}}};

static double clamp(double u)
{{
    if (u > {PRE}_MAX_FORCE_N) {{
        return {PRE}_MAX_FORCE_N;
    }}
    if (u < -{PRE}_MAX_FORCE_N) {{
        return -{PRE}_MAX_FORCE_N;
    }}
    return u;
}}

void {pre}_init({pre}_state *s)
{{
    size_t i;
    for (i = 0; i < {PRE}_N_STATES + 1; ++i) {{
        s->x[i] = 0.0;
    }}
}}

double {pre}_step({pre}_state *s, const double y[{PRE}_N_MEASUREMENTS])
{{
    double u = 0.0;
    double ua;
{body_states}
}}
"""
    return {f"{pre}.h": header, f"{pre}.c": source}
