"""Hostile-input fuzzing of a generated controller's step and estimator's step under sanitizers.

Used by tests/test_codegen_c.py and tests/test_misra.py (one example, each precision) and by the
all-examples gate tests/misra_check.py.  `run_fuzz` builds a harness with AddressSanitizer and
UndefinedBehaviorSanitizer around `<name>.c` (and `<name>_estimator.c`) and drives it until it
has made `n` calls with at least one hostile input: NaN, +-Inf, huge, denormal and signed-zero
values in q, ref, the measurement and the applied input; dt negative, zero, NaN or Inf; a NULL
reference, state, parameter, input or output pointer; a parameter struct with one member made
invalid (NaN, Inf, negative, huge).  After every call it checks what the headers promise:

controller  the status is out.status, its bits are the documented ones; every output member is
            finite; |u| <= u_limit where u_limit > 0; a refused step (NULL_ARGUMENT, BAD_PARAMS,
            NONFINITE_INPUT) zeroes the output; SINGULAR means u = U = 0, FALLBACK U = 0,
            SATURATED |u| = u_limit; the integrators do not move on a step that refused, was
            singular, fell back or saturated; the state is finite.
estimator   the status bits are the estimator's own; q^ is finite; the estimator's state is finite;
            a NULL argument gives NULL_ARGUMENT; the measured step's output is finite and its
            status is out.status.

A harness exits with the code of the first broken promise (and a sanitizer report aborts it), and
prints its counts as "word count" pairs.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

from cflags import SANITIZE

__all__ = ["CONTROLLER_FUZZ", "ESTIMATOR_FUZZ", "compiler", "interface_of", "run_fuzz"]

_COMMON = r"""
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "NAME_HEADER"

typedef NAME_real real;
static uint64_t rng = 88172645463325252ULL;
static long hostile;  /* inputs of the current call that are not nominal */
static uint64_t next(void) { rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17; return rng; }
static double unit(void) { return (double)(next() >> 11) * (1.0 / 9007199254740992.0); }
static real tiny(void) { return sizeof(real) == sizeof(float) ? (real)(FLT_MIN * unit()) : (real)(DBL_MIN * unit()); }
static real pick(double scale)
{
    hostile++;
    switch (next() % 14) {
    case 0: return (real)NAN;
    case 1: return (real)INFINITY;
    case 2: return -(real)INFINITY;
    case 3: return (real)1e30 * (real)(unit() - 0.5);
    case 4: return tiny();                               /* denormal */
    case 5: return -tiny();
    case 6: return (real)0;
    case 7: return -(real)0;
    case 8: return sizeof(real) == sizeof(float) ? (real)FLT_MAX : (real)DBL_MAX;
    case 9: return (real)-1;
    case 10: { double e = (unit() - 0.5) * 600.0; return (real)((unit() - 0.5) * pow(10.0, e > 300 ? 300 : e)); }
    default: return (real)(scale * 40.0 * (unit() * 2.0 - 1.0));   /* far outside the nominal range */
    }
}
static real nominal(double scale) { return (real)(scale * (unit() * 2.0 - 1.0)); }
static int all_finite(const real *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
    return 1;
}
static real hostile_dt(void)
{
    hostile++;
    switch (next() % 6) {
    case 0: return (real)0;
    case 1: return (real)-1e-3;
    case 2: return (real)NAN;
    case 3: return (real)INFINITY;
    case 4: return -(real)INFINITY;
    default: return pick(1.0);
    }
}
"""

CONTROLLER_FUZZ = _COMMON.replace("NAME_HEADER", "NAME.h") + r"""
static int out_finite(const NAME_output *o)
{
    return isfinite(o->u) && isfinite(o->U) && isfinite(o->sigma) && isfinite(o->b) && all_finite(o->e, 4)
           && all_finite(o->x, 4);
}
static int out_zero(const NAME_output *o)
{
    int i;
    for (i = 0; i < 4; ++i) if (o->e[i] != 0 || o->x[i] != 0) return 0;
    return o->u == 0 && o->U == 0 && o->sigma == 0 && o->b == 0;
}
int main(int argc, char **argv)
{
    const long n = argc > 1 ? atol(argv[1]) : 100000;
    const int all_bits = NAME_STATUS_NONFINITE_INPUT | NAME_STATUS_OUT_OF_DOMAIN | NAME_STATUS_SINGULAR
                         | NAME_STATUS_SATURATED | NAME_STATUS_STATE_LIMIT | NAME_STATUS_BAD_PARAMS
                         | NAME_STATUS_NULL_ARGUMENT | NAME_STATUS_B_FLOORED | NAME_STATUS_FALLBACK;
    const int refused = NAME_STATUS_NULL_ARGUMENT | NAME_STATUS_BAD_PARAMS | NAME_STATUS_NONFINITE_INPUT;
    const int frozen = refused | NAME_STATUS_SINGULAR | NAME_STATUS_FALLBACK | NAME_STATUS_SATURATED;
    long calls = 0, hostile_calls = 0, counts[10] = {0};
    NAME_params p, def;
    NAME_state s, before;
    NAME_output out;
    NAME_default_params(&def);
    NAME_init(&s, &def, (real[4]){0, 0, 0, 0}, NULL);
    while (hostile_calls < n) {
        real q[4], ref[5], dt;
        int i, st, which = (int)(next() % 100);
        hostile = 0;
        p = def;
        if (next() % 12 == 0) {  /* a perturbed or broken parameter */
            real *raw = (real *)&p;
            raw[next() % (sizeof p / sizeof(real))] = pick(10.0);
        }
        for (i = 0; i < 4; ++i) q[i] = (next() % 4) ? nominal(i == 2 ? 1.6 : 3.0) : pick(5.0);
        for (i = 0; i < 5; ++i) ref[i] = (next() % 8) ? nominal(0.5) : pick(5.0);
        dt = (next() % 6) ? (real)1e-3 : hostile_dt();
        memset(&out, 0x5a, sizeof out);  /* stale bytes: every member must be written */
        before = s;
        if (which < 2) {
            st = NAME_init(&s, &p, q, (next() % 2) ? ref : NULL);
            if (st & ~all_bits) return 10;
        } else if (which < 4) {  /* NULL pointers */
            hostile++;
            switch (next() % 5) {
            case 0: st = NAME_step(NULL, &p, q, ref, dt, &out); break;
            case 1: st = NAME_step(&s, NULL, q, ref, dt, &out); break;
            case 2: st = NAME_step(&s, &p, NULL, ref, dt, &out); break;
            case 3: st = NAME_step(&s, &p, q, ref, dt, NULL); break;
            default: st = NAME_init(NULL, &p, q, ref); break;
            }
            if (st != NAME_STATUS_NULL_ARGUMENT) return 11;
            if (memcmp(&s, &before, sizeof s) != 0) return 12;
            counts[9]++;
        } else {
            const int null_ref = (int)(next() % 4 == 0);
            if (null_ref) hostile++;
            st = NAME_step(&s, &p, q, null_ref ? NULL : ref, dt, &out);
            if (out.status != st) return 2;
            if (st & ~all_bits) return 3;
            if (!out_finite(&out)) return 4;
            if (p.u_limit > 0 && isfinite(p.u_limit) && fabs((double)out.u) > (double)p.u_limit) return 5;
            if ((st & refused) && !out_zero(&out)) return 6;
            if ((st & NAME_STATUS_SINGULAR) && (out.u != 0 || out.U != 0)) return 7;
            if ((st & NAME_STATUS_FALLBACK) && out.U != 0) return 8;
            if ((st & NAME_STATUS_SATURATED) && fabs((double)out.u) != (double)p.u_limit) return 9;
            if ((st & frozen) && memcmp(&s, &before, sizeof s) != 0) return 13;
        }
        if (!all_finite((const real *)&s, sizeof s / sizeof(real))) return 14;
        calls++;
        if (hostile > 0) hostile_calls++;
        for (i = 0; i < 9; ++i) if (st & (1 << i)) counts[i]++;
    }
    printf("calls %ld hostile %ld nonfinite %ld domain %ld singular %ld saturated %ld limit %ld badparams %ld "
           "null %ld floored %ld fallback %ld nullcalls %ld\n", calls, hostile_calls, counts[0], counts[1],
           counts[2], counts[3], counts[4], counts[5], counts[6], counts[7], counts[8], counts[9]);
    return 0;
}
"""

ESTIMATOR_FUZZ = _COMMON.replace("NAME_HEADER", "NAME_estimator.h") + r"""
int main(int argc, char **argv)
{
    const long n = argc > 1 ? atol(argv[1]) : 100000;
    const int est_bits = NAME_STATUS_NONFINITE_INPUT | NAME_STATUS_BAD_PARAMS | NAME_STATUS_MEASUREMENT_STALE
                         | NAME_STATUS_MEASUREMENT_LOST | NAME_STATUS_NULL_ARGUMENT;
    long calls = 0, hostile_calls = 0, counts[6] = {0};
    NAME_estimator_params ep, def;
    NAME_estimator_state es;
    NAME_params lp;
    NAME_state ls;
    NAME_output out;
    real y[NAME_N_Y], qhat[4], ref[5] = {0, 0, 0, 0, 0};
    int i, st;
    NAME_estimator_default_params(&def);
    NAME_default_params(&lp);
    for (i = 0; i < NAME_N_Y; ++i) y[i] = (real)0.1;
    NAME_init_measured(&ls, &lp, &es, &def, y, ref, (real)1e-3, &out);
    while (hostile_calls < n) {
        real dt;
        int fresh = (int)(next() % 10 != 0), which = (int)(next() % 100);
        hostile = 0;
        dt = (next() % 6) ? (real)1e-3 : hostile_dt();
        ep = def;
        if (next() % 12 == 0) {  /* a perturbed or broken parameter */
            real *raw = (real *)&ep;
            raw[next() % (sizeof ep / sizeof(real))] = pick(10.0);
        }
        for (i = 0; i < NAME_N_Y; ++i) y[i] = (next() % 5) ? nominal(0.5) : pick(5.0);
        if (which < 3) {  /* NULL pointers */
            hostile++;
            switch (next() % 5) {
            case 0: st = NAME_estimator_step(NULL, &ep, y, fresh, dt, qhat); break;
            case 1: st = NAME_estimator_step(&es, NULL, y, fresh, dt, qhat); break;
            case 2: st = NAME_estimator_step(&es, &ep, NULL, fresh, dt, qhat); break;
            case 3: st = NAME_estimator_step(&es, &ep, y, fresh, dt, NULL); break;
            default: st = NAME_estimator_init(NULL, &ep, y, qhat); break;
            }
            if (st != NAME_STATUS_NULL_ARGUMENT) return 11;
            counts[5]++;
        } else if (which < 5) {
            st = NAME_estimator_init(&es, &ep, y, qhat);
            if (!all_finite(qhat, 4)) return 3;
            if (st & ~est_bits) return 12;
        } else if (which < 65) {
            /* the input applied over the last period, as the caller passes it (the state holds it as it
               is until this step uses it) */
            NAME_estimator_applied(&es, (next() % 10) ? nominal(20.0) : pick(1e3));
            st = NAME_estimator_step(&es, &ep, y, fresh, dt, qhat);
            if (!all_finite(qhat, 4)) return 2;
            if (st & ~est_bits) return 13;
        } else {
            st = NAME_step_measured(&ls, &lp, &es, &ep, y, fresh, ref, dt, &out);
            if (!(isfinite(out.u) && isfinite(out.U) && isfinite(out.sigma))) return 4;
            if (out.status != st) return 5;
            if (lp.u_limit > 0 && fabs((double)out.u) > (double)lp.u_limit) return 6;
        }
        if (st < 0 || st >= 2048) return 7;
        if (!all_finite((const real *)&es, sizeof es / sizeof(real))) return 8;
        if (!all_finite((const real *)&ls, sizeof ls / sizeof(real))) return 9;
        calls++;
        if (hostile > 0) hostile_calls++;
        if (st & NAME_STATUS_NONFINITE_INPUT) counts[0]++;
        if (st & NAME_STATUS_BAD_PARAMS) counts[1]++;
        if (st & NAME_STATUS_MEASUREMENT_STALE) counts[2]++;
        if (st & NAME_STATUS_MEASUREMENT_LOST) counts[3]++;
        if (st == 0) counts[4]++;
    }
    printf("calls %ld hostile %ld nonfinite %ld badparams %ld stale %ld lost %ld ok %ld nullcalls %ld\n", calls,
           hostile_calls, counts[0], counts[1], counts[2], counts[3], counts[4], counts[5]);
    return 0;
}
"""


def compiler() -> str | None:
    """The C compiler of the sanitizer builds: clang, else gcc, else None.

    Returns
    -------
    str or None
    """
    return shutil.which("clang") or shutil.which("gcc")


def run_fuzz(folder: Path, name: str, precision: str, n: int, estimator: bool = False,
             timeout: float = 1200.0) -> dict[str, int]:
    """Build and run one harness on the generated files in `folder`; its counts, or AssertionError.

    Parameters
    ----------
    folder : Path
        The folder with `<name>.c/.h` (and `<name>_estimator.c/.h`).
    name : str
        The controller's name.
    precision : {"double", "single"}
    n : int
        Calls with a hostile input to make.
    estimator : bool, optional
        Fuzz the estimator's step (and the measured step) instead of the controller's.
    timeout : float, optional
        Seconds the run may take.

    Returns
    -------
    dict of str to int
        The harness's counts: ``calls``, ``hostile`` and one per status bit.

    Raises
    ------
    AssertionError
        The harness did not build, broke a promise (its exit code) or a sanitizer reported.
    """
    cc = compiler()
    if cc is None:
        raise AssertionError("no C compiler")
    build = Path(folder) / f"fuzz_{'estimator' if estimator else 'controller'}_{precision}"
    build.mkdir(exist_ok=True)
    source = (ESTIMATOR_FUZZ if estimator else CONTROLLER_FUZZ).replace("NAME_N_Y", f"{name.upper()}_N_Y")
    source = source.replace("NAME_STATUS", f"{name.upper()}_STATUS").replace("NAME", name)
    (build / "fuzz.c").write_text(source)
    flags = [*SANITIZE, f"-I{folder}"] + ([f"-D{name.upper()}_SINGLE"] if precision == "single" else [])
    sources = [build / "fuzz.c", Path(folder) / f"{name}.c"]
    if estimator:
        sources.append(Path(folder) / f"{name}_estimator.c")
    exe = build / "fuzz"
    proc = subprocess.run([cc, *flags, *map(str, sources), "-lm", "-o", str(exe)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise AssertionError(f"the fuzz harness of {name} did not build:\n{proc.stderr[-3000:]}")
    run = subprocess.run([str(exe), str(n)], capture_output=True, text=True, timeout=timeout)
    if run.returncode != 0:
        raise AssertionError(f"{name} {precision} {'estimator' if estimator else 'controller'}: exit "
                             f"{run.returncode}\n{run.stdout}\n{run.stderr[-3000:]}")
    words = run.stdout.split()
    return dict(zip(words[::2], map(int, words[1::2])))


def interface_of(folder: Path, name: str) -> dict:
    """The generated `<name>_interface.json` (whether the model declares an estimator, its status bits).

    Parameters
    ----------
    folder : Path
    name : str

    Returns
    -------
    dict
    """
    return json.loads((Path(folder) / f"{name}_interface.json").read_text())
