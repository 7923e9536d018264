"""Layouts of the step kernels' parameter, state and output arrays (no numba needed).

Shared by the one-wheel kernel (:mod:`._stepper_kernel`), the N-wheel kernel (one
row per unknown) and the classes that fill them, so that importing a stepper
does not import numba (the start-up of a run that uses the compiled-ahead kernel,
:mod:`._aot`).
"""

# Float parameters, integer state, float state and outputs of the kernel.
_P_MASS, _P_HERTZ, _P_LAW, _P_KLIN, _P_PREF, _P_DREF, _P_COUPLING, _P_SLEEPER = range(8)
_I_STEP, _I_HEAD, _I_ROW0 = range(3)
_F_Z, _F_V, _F_P, _F_P0, _F_W, _F_S, _F_ZW_IN = range(7)
_O_P, _O_ZW, _O_W, _O_S, _O_ITER = range(5)
MAX_ITERATIONS = 60
