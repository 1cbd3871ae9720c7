"""The benchmark figures as the Markdown the README shows."""

from __future__ import annotations


def _f(v, digits=3):
    if isinstance(v, float):
        return f"{v:.{digits}g}" if abs(v) < 1e3 else f"{v:,.0f}"
    return str(v)


def markdown(fig: dict) -> str:
    m = fig["machine"]
    lines = [f"Benchmarks (`{fig['command']}`, {fig['date']}; {m['cpu']}, {m['cores']} cores, "
             f"Python {m['python']}, Numba {m['numba']}); {fig['subject']}, RK4 step "
             f"{fig['step_s'] * 1e3:g} ms; medians of repeats in one run.", ""]
    rows = []
    k = fig.get("kernels")
    if k:
        rows += [("right-hand side", f"{k['rhs_us']:.2f} us"),
                 ("  mass matrix and forcing (generated)", f"{k['mass_matrix_forcing_us']:.2f} us"),
                 ("  torque generators (10 CC solves)", f"{k['torque_generators_us']:.2f} us"),
                 ("  solve M udot = F: generated sparse Cholesky",
                  f"{k['solve_generated_sparse_us']:.3f} us"),
                 ("  ... dense Cholesky loop (before) / LAPACK",
                  f"{k['solve_dense_cholesky_us']:.3f} / {k['solve_lapack_us']:.3f} us "
                  f"(sparse x{k['solve_sparse_speedup']:.1f} faster than dense)")]
    t = fig.get("throughput")
    if t:
        rows += [("takeoffs per second, one core (serial)", _f(t["serial_takeoffs_per_s"])),
                 ("takeoffs per second, 1 / 2 Numba threads",
                  f"{_f(t['batch_1_threads_takeoffs_per_s'])} / "
                  f"{_f(t['batch_2_threads_takeoffs_per_s'])} (parallel efficiency "
                  f"{t['parallel_efficiency_2_threads']:.0%})"),
                 ("Opt 1 objective, points per second, 1 / 2 threads (batches of 2)",
                  f"{_f(t['opt1_objective_points_per_s_1_thread'])} / "
                  f"{_f(t['opt1_objective_points_per_s'])} (efficiency "
                  f"{t['opt1_objective_points_parallel_efficiency']:.0%})"),
                 ("Opt 4 robust objective, points per second, 1 / 2 threads (4 takeoffs each)",
                  f"{_f(t['opt4_robust_points_per_s_1_thread'])} / "
                  f"{_f(t['opt4_robust_points_per_s'])} (efficiency "
                  f"{t['opt4_robust_points_parallel_efficiency']:.0%})")]
        for kind in (1, 4):
            a = f"opt{kind}_annealing"
            if f"{a}_evaluations_per_s" in t:
                rows.append((f"Opt {kind} annealing inside a study, evaluations per second, "
                             f"2 threads: without / with reuse of stored starts",
                             f"{_f(t[f'{a}_evaluations_per_s_no_reuse'])} / "
                             f"{_f(t[f'{a}_evaluations_per_s'])} (x"
                             f"{t[f'{a}_reuse_speedup']:.2f} paired; "
                             f"{t[f'{a}_reused_share_of_steps']:.0%} of steps reused)"))
        for name, label, workers in (
                ("match", "the shipped recording's match (standard schedule)",
                 "1 / 2 processes"),
                ("opt1", "Opt 1", "1 / 2 threads"), ("opt4", "Opt 4", "1 / 2 threads")):
            a = f"{name}_annealing"
            if f"{a}_two_over_one" in t:
                rows.append((f"{label} annealing with reuse, evaluations per second, "
                             f"{workers} (the same run)",
                             f"{_f(t[f'{a}_one_worker_per_s'])} / "
                             f"{_f(t[f'{a}_two_workers_per_s'])} (x"
                             f"{t[f'{a}_two_over_one']:.2f} paired)"))
    s = fig.get("startup")
    if s:
        rows += [("make derive (full / rigid)",
                  f"{s['derive_full_s']:.1f} / {s['derive_rigid_s']:.1f} s"),
                 ("first takeoff in a new process: empty Numba cache / cached",
                  f"{s['first_compile_takeoff_s']:.1f} / {s['cached_start_takeoff_s']:.1f} s")]
    fl = fig.get("flops")
    if fl:
        rows += [("flops per right-hand side (generated code only)",
                  f"{fl['generated_flops_per_rhs']:,} + "
                  f"{fl['generated_sin_cos_sqrt_per_rhs']} sin/cos/sqrt"),
                 ("achieved / machine scalar / SIMD limit",
                  f"{fl['achieved_gflops']:.2f} / {fl['machine_scalar_gflops']:.2f} / "
                  f"{fl['machine_simd_gflops']:.2f} GFLOP/s ({fl['share_of_scalar_limit']:.0%} "
                  f"of scalar, {fl['share_of_simd_limit']:.0%} of SIMD)")]
    d = fig.get("diagnosis")
    if d:
        rows += [("gap diagnosis: one comparison with the recording (simulation reused)",
                  f"{d['processing_ms']:.2f} ms"),
                 ("gap diagnosis: annealing on the compared channels, evaluations per "
                  "second, one core", _f(d["anneal_fit_per_s"]))]
    lines += ["| figure | value |", "|---|---|", *[f"| {a} | {b} |" for a, b in rows]]
    if t:
        lines += ["", "| step (ms) | worst / median peak-height error vs 0.05 ms (mm) | "
                  "takeoffs/s, 2 threads |", "|---|---|---|"]
        lines += [f"| {r['step_ms']:g} | {r['max_peak_height_error_mm']:.2f} / "
                  f"{r['median_peak_height_error_mm']:.2f} | {_f(r['takeoffs_per_s_2_threads'])} |"
                  for r in t["by_step"]]
        lines += ["", "| takeoffs simulated together | takeoffs/s, 2 threads |", "|---|---|"]
        lines += [f"| {r['batch_size']} | {_f(r['takeoffs_per_s_2_threads'])} |"
                  for r in t["by_batch_size"]]
    ig = fig.get("integrators")
    if ig:
        lines += ["", "| step scheme (0.4 ms fine step) | worst / median peak-height error vs "
                  "RK4 0.05 ms (mm) | right-hand sides a takeoff | takeoffs/s, 1 core / 2 threads "
                  "| Opt 1 / Opt 4 annealing in a study, evaluations/s |", "|---|---|---|---|---|"]
        for sc in ("rk4", "hybrid"):
            lines.append(f"| {sc} | {ig[f'{sc}_max_peak_height_error_mm']:.2f} / "
                         f"{ig[f'{sc}_median_peak_height_error_mm']:.2f} | "
                         f"{ig[f'{sc}_median_rhs_per_takeoff']:,.0f} | "
                         f"{_f(ig[f'serial_{sc}_per_s'])} / {_f(ig[f'two_threads_{sc}_per_s'])} | "
                         f"{_f(ig[f'opt1_{sc}_per_s'])} / {_f(ig[f'opt4_{sc}_per_s'])} |")
        lines.append(f"| hybrid / rk4, paired | | | x{ig['serial_hybrid_over_rk4']:.2f} / "
                     f"x{ig['two_threads_hybrid_over_rk4']:.2f} | "
                     f"x{ig['opt1_hybrid_over_rk4']:.2f} / x{ig['opt4_hybrid_over_rk4']:.2f} |")
    alt = fig.get("alternatives")
    if alt:
        lines += ["", "| route (each at its own 1 mm peak-height accuracy) | setting | "
                  "error [mm] | takeoffs/s | this project is faster by |", "|---|---|---|---|---|"]
        lam = alt.get("lambdify_route", {})
        for method in ("rk45", "lsoda", "radau"):
            if f"{method}_takeoffs_per_s" in lam:
                lines.append(f"| SymPy lambdify + solve_ivp {method.upper()} (one core) | rtol "
                             f"{lam[f'{method}_rtol']:g} | {lam[f'{method}_peak_error_mm']:.2f} | "
                             f"{_f(lam[f'{method}_takeoffs_per_s'])} | "
                             f"x{lam[f'project_speedup_vs_{method}']:.0f} |")
            elif f"{method}_reference_rtol" in lam:
                lines.append(f"| SymPy lambdify + solve_ivp {method.upper()} | none within 1 mm "
                             f"| | | |")
        mj = alt.get("mujoco_route", {})
        if "chosen_takeoffs_per_s_1_thread" in mj:
            lines.append(f"| MuJoCo, rigid chain, 1 / 2 threads | {mj['chosen_integrator']} "
                         f"{mj['chosen_step_ms']:g} ms | {mj['chosen_peak_error_mm']:.2f} | "
                         f"{_f(mj['chosen_takeoffs_per_s_1_thread'])} / "
                         f"{_f(mj['chosen_takeoffs_per_s_2_threads'])} | "
                         f"x{mj['project_over_mujoco_1_thread_ratio']:.1f} (one thread) |")
        if lam.get("lambdify_rhs_us"):
            lines.append(f"\nOne right-hand side through lambdify: {lam['lambdify_rhs_us']:.1f} us "
                         f"(x{lam['rhs_cost_ratio']:.0f} the generated code's).")
        for route, vals in alt.items():
            if "skipped" in vals:
                lines.append(f"\n{route}: skipped ({vals['skipped']}).")
    return "\n".join(lines) + "\n"
