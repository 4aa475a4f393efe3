"""Property tests over random parameter sets: every run is either finite with the
energy bound, or ends with a clear status."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flangedyn as fd

pos = st.floats(min_value=1e-2, max_value=1e4, allow_nan=False)
stiff = st.floats(min_value=1e3, max_value=1e9, allow_nan=False)


@st.composite
def systems(draw):
    model = draw(st.sampled_from(list(fd.SPRING_MODELS)))
    cls = fd.SPRING_MODELS[model]
    coeffs = {}
    for name in cls.coefficient_info:
        if name in cls.stiff_coefficients:
            coeffs[name] = draw(stiff)
        else:
            coeffs[name] = draw(st.floats(min_value=-1e9, max_value=1e9, allow_nan=False))
    s = fd.System(draw(pos), draw(pos), draw(st.floats(0.05, 5.0)),
                  fd.make_spring(model, **coeffs),
                  draw(st.sampled_from(fd.FORMULATIONS)))
    # mL²/J spans 2.5e-9 … 2.5e7 here: the solvers work in (u, θ), where the mass
    # matrix is diagonal, so no range of coupling needs excluding
    return s


# a rest or 1 µm/s … 10 m/s either way (subnormal speeds make E itself subnormal)
velocities = st.one_of(st.just(0.0), st.floats(1e-6, 10.0), st.floats(-10.0, -1e-6))


# derandomize: the same 100 examples on every CI run (no flaky CI); change the
# seed or run with --hypothesis-seed to explore further
@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(s=systems(), v=velocities, w=velocities,
       periods=st.floats(0.5, 20))
def test_random_runs_are_finite_with_energy_bound_or_clear_status(s, v, w, periods):
    k0 = float(s.spring.tangent(0.0, s.formulation))
    g = sum(abs(x) for x in s.inverse_mass_delta)
    period = 2 * np.pi / np.sqrt(k0 * g)
    r = fd.simulate(s, u_dot0=v, theta_dot0=w, t_end=periods * period, n_points=257)
    assert r.status in fd.STATUSES and r.message
    arrays = (r.delta1, r.delta2, r.delta_dot1, r.delta_dot2, r.energy)
    assert all(np.all(np.isfinite(a)) for a in arrays)
    if r.ok:
        assert r.t.size == 257
        # energy_drift is relative to the size of the terms of E (E0 in the well
        # around δ = 0). Where those terms outgrow E0 a million-fold (a second well
        # of a cubic law at deflections ≳ 10³ × the first's) the motion crosses
        # the barrier at enormous speed and is chaotic; there the bound is 1e-8.
        # The drift of a fixed-tolerance integrator grows with the number of
        # oscillations: 1e-9 over 20 of them (a hardening law can oscillate
        # hundreds of times faster than its small-motion period; each spring
        # changes sign about twice per oscillation).
        oscillations = len(r.switches) / 4
        bound = 1e-9 if r.energy_scale <= 1e6 * abs(r.energy0) else 1e-8
        bound *= max(1.0, oscillations / 20)
        assert r.energy_drift <= bound, (r.energy_drift, r.energy_scale / r.energy0)
    else:
        assert r.t_stop is not None and r.t.size <= 257
    # the zone reported at each instant agrees with the springs' signs wherever a
    # spring is clearly off zero (no missed or spurious switch)
    tension1 = np.isin(r.zone, (1, 2))
    tension2 = np.isin(r.zone, (1, 4))
    for d, ten in ((r.delta1, tension1), (r.delta2, tension2)):
        clear = np.abs(d) > 1e-9 * max(np.abs(d).max(initial=0.0), 1e-300)
        assert np.array_equal((d > 0)[clear], ten[clear])
