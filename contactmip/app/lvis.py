"""`contactmip lvis train | fit | eval | sample`: the LVIS pipeline from the command line
(thesis ch. 5).

    contactmip lvis train --model cartpole --minutes 20 --workers 2 --out runs/cp
    contactmip lvis train --model cartpole --vary wall_distance --minutes 20 --out runs/walls
    contactmip lvis fit --run runs/cp --epochs 100
    contactmip lvis eval --run runs/cp --out out/lvis [--engine lcp|mujoco|both]
    contactmip lvis eval --model humanoid --controllers lqr --engine both --out out/h
    contactmip lvis eval --run runs/walls --wall-distance 0.4 1.0 1.5 2.5 --out out/walls
    contactmip lvis sample --model cartpole --x0 0 0 0 3 --time-limit 3
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

import numpy as np

from contactmip.app import argtypes
from contactmip.errors import InputError
from contactmip.contact.spec import shipped
from contactmip.mip import BACKENDS

MAX_GRID = 101  # grid cells per axis: 10201 runs per controller
MAX_SECONDS = 600.0  # one evaluation run: 60000 plant ticks
EVAL_ENGINES = {"lcp": ("lcp",), "mujoco": ("mujoco",), "both": ("lcp", "mujoco")}
EVAL_CONTROLLERS = {"lqr": "LQR", "mpc-lqr": "MPC + LQR", "lvis": "LVIS", "policy": "policy net",
                    "upper": "upper-bound only", "lower": "lower-bound only",
                    "lvis-mirrored": "LVIS (mirror-averaged)"}  # --controllers -> display name
MAX_TICK_SECONDS = 60.0  # --onestep-time-limit


def register(sub) -> None:
    p = sub.add_parser("lvis", help="LVIS: interval samples, training, DAgger, evaluation")
    lsub = p.add_subparsers(dest="lvis_command", metavar="ACTION", required=True)

    t = lsub.add_parser("train", help="DAgger data collection and training into a run directory "
                                      "(resumes when the directory exists)")
    t.add_argument("--model", default="cartpole", metavar="NAME|FILE",
                   help="a shipped model (" + ", ".join(shipped()) + ") or a model file "
                        "(.toml, docs/model-files.md); default cartpole")
    t.add_argument("--minutes", type=argtypes.positive_float, required=True,
                   help="wall-clock budget for collecting; a rollout running at the deadline "
                        "stops before its next step and is kept as a partial rollout, which the "
                        "next run of the same --out continues (training rounds are not cut)")
    t.add_argument("--out", required=True, help="run directory (new, empty, or a run to resume)")
    g = t.add_mutually_exclusive_group()
    g.add_argument("--workers", type=argtypes.positive_int, default=None,
                   help="local worker processes (default 2; 1 runs in this process)")
    g.add_argument("--ray", metavar="ADDRESS", help="run rollouts on a Ray cluster ('auto')")
    t.add_argument("--seed", type=argtypes.nonnegative_int, default=0)
    _sample_options(t)
    t.add_argument("--iterations", type=argtypes.positive_int,
                   help="stop once this many DAgger iterations are done")
    t.add_argument("--rollouts", type=argtypes.bounded(int, 1, 1000), default=None,
                   help="rollouts per DAgger iteration, 1-1000 (default: the model file's "
                        "[dagger], 3)")
    t.add_argument("--steps", type=argtypes.positive_int, default=None,
                   help="max steps per rollout (default: the model file's [dagger], cart-pole 100, "
                        "humanoid 25)")
    t.add_argument("--epochs", type=argtypes.positive_int, default=None,
                   help="training epochs per iteration (default: the model file's [training], "
                        "cart-pole 50, humanoid 30)")
    t.add_argument("--batch-size", type=argtypes.positive_int, default=None,
                   help="training minibatch (default: the model file's [training], else 1 as in "
                        "the original); larger is faster")
    t.add_argument("--mirror", action=argparse.BooleanOptionalAction, default=None,
                   help="(x,u)->(-x,-u) augmentation (default: on when the model file declares "
                        "mirror = true, as the cart-pole's does)")
    t.add_argument("--vary", nargs="+", metavar="PARAMETER", default=(),
                   help="environment parameters of the model file ([parameters.NAME], e.g. the "
                        "cart-pole's wall_distance) drawn uniformly from their range per rollout "
                        "and given to the nets as inputs (thesis 5.5)")
    t.add_argument("--baselines", action="store_true",
                   help="also train the upper-bound-only and lower-bound-only nets")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=run_train)

    f = lsub.add_parser("fit", help="more training epochs of a run's nets on its whole dataset "
                                    "(no new samples); checkpointed like a DAgger round")
    f.add_argument("--run", required=True, help="run directory made by 'lvis train'")
    f.add_argument("--epochs", type=argtypes.positive_int, required=True)
    f.set_defaults(func=run_fit)

    e = lsub.add_parser("eval", help="the grid of thesis 5.4.1 / 5.4.2 (the model file's "
                                     "[evaluation] table) and the figures")
    src = e.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", help="run directory made by 'lvis train', or a shipped run's name "
                                   "(cartpole)")
    src.add_argument("--model", metavar="NAME|FILE",
                     help="no trained run: evaluate controllers that need no net (--controllers "
                          "lqr mpc-lqr) on a shipped model (" + ", ".join(shipped()) + ") or a "
                          "model file")
    e.add_argument("--controllers", nargs="+", choices=[*EVAL_CONTROLLERS], metavar="NAME",
                   help="controllers to evaluate: " + ", ".join(EVAL_CONTROLLERS) + " (default "
                        "with --run: lvis mpc-lqr policy and the one-bound nets the run has; "
                        "required with --model)")
    e.add_argument("--grid", type=argtypes.bounded(int, 1, MAX_GRID), default=None,
                   help=f"grid cells per axis, 1-{MAX_GRID} (default: the model file's, cart-pole "
                        f"11, humanoid 15)")
    e.add_argument("--cells", type=argtypes.nonnegative_int, nargs="+", metavar="I",
                   help="run only these cells of the grid (row-major indices; the figures leave "
                        "the others blank)")
    e.add_argument("--onestep-time-limit", type=argtypes.bounded(float, 1e-3, MAX_TICK_SECONDS),
                   default=None, metavar="S",
                   help="seconds per tick of the one-step MIQP (models with several inputs: the "
                        "humanoid); an answer found by then is re-checked against the tick's "
                        "rows, none is a failed run (default: no limit)")
    e.add_argument("--out", required=True, help="output folder for figures and eval.json")
    e.add_argument("--workers", type=argtypes.positive_int, default=2)
    e.add_argument("--seconds", type=argtypes.bounded(float, 0.01, MAX_SECONDS), default=4.0,
                   help=f"length of each run, 0.01-{MAX_SECONDS:g} s (thesis: 4)")
    e.add_argument("--slice-samples", type=argtypes.bounded(int, 0, MAX_GRID), default=None,
                   help=f"fresh samples along the Fig. 5-4 slice of a run, 0-{MAX_GRID} "
                        f"(default 9; 0: none; the --wall-distance evaluation draws Fig. "
                        f"5-14's instead)")
    e.add_argument("--no-figures", action="store_true")
    e.add_argument("--mirror-averaged", action="store_true",
                   help="also evaluate LVIS on the even part (J(x) + J(-x)) / 2 of the run's net")
    e.add_argument("--engine", choices=[*EVAL_ENGINES], default="lcp",
                   help="plant of the grid: the LCP simulator (default), MuJoCo's soft contact, "
                        "or both side by side")
    e.add_argument("--mujoco-solref", type=argtypes.finite_float, nargs=2,
                   metavar=("TIMECONST", "DAMPING"),
                   help="MuJoCo contact time constant [s] and damping ratio (default: "
                        "contact.MujocoOptions, 0.005 1)")
    e.add_argument("--wall-distance", type=argtypes.positive_float, nargs="+", metavar="D",
                   help="evaluate the grid at each wall distance [m] (the model's wall_distance "
                        "parameter, thesis 5.5), trained and untrained values side by side; a "
                        "run trained with --vary wall_distance is evaluated this way at 1.5 m "
                        "when no distance is given")
    e.add_argument("--fig-samples", type=argtypes.bounded(int, 0, 1000), default=24,
                   help="fresh MIQP samples on the Fig. 5-14 axes (varied runs), 0-1000")
    e.add_argument("--fig-seed", type=argtypes.nonnegative_int, default=None,
                   help="seed of those samples (default: a fresh one, printed)")
    e.set_defaults(func=run_eval)

    s = lsub.add_parser("sample", help="one interval sample, printed as one JSON line")
    s.add_argument("--model", default="cartpole", metavar="NAME|FILE",
                   help="a shipped model (" + ", ".join(shipped()) + ") or a model file "
                        "(.toml, docs/model-files.md); default cartpole")
    s.add_argument("--x0", type=argtypes.finite_float, nargs="+", required=True,
                   metavar="X", help="initial state (cart-pole: x theta xdot thetadot)")
    _sample_options(s)
    s.set_defaults(func=run_sample)


def _sample_options(p) -> None:
    p.add_argument("--time-limit", type=argtypes.bounded(float, 1e-3, 1e9), default=3.0,
                   help="seconds per MIQP, 0.001 to 1e9 (default 3)")
    p.add_argument("--gap", type=argtypes.gap, default=0.01,
                   help="relative gap to stop at, in [0, 1) (0.01)")
    p.add_argument("--backend", choices=sorted(BACKENDS), default=None,
                   help="contactmip.mip back-end (default: the one measured ahead for the model, "
                        "docs/tuning.md: bnb, with restrictions for models with several inputs "
                        "such as the humanoid)")
    p.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                   help="what --time-limit counts: wall-clock seconds (default, as the original) "
                        "or the solver's CPU seconds, so samples do not depend on the machine's "
                        "load (scip and bnb)")


def _model_arg(model: str) -> str:
    """A shipped name as given; a model file as an absolute path, so a run resumes anywhere."""
    return str(Path(model).resolve()) if model not in shipped() and Path(model).is_file() \
        else model


def _sample_config(args):
    """The model's measured sample defaults (``SampleConfig.for_model``) with the options given."""
    from contactmip.lvis.collect import model_by_name
    from contactmip.lvis.sample import SampleConfig
    given = {"backend": args.backend} if args.backend else {}
    return SampleConfig.for_model(model_by_name(args.model)[0], time_limit=args.time_limit,
                                  gap=args.gap, clock=args.clock, **given)


def run_sample(args) -> int:
    from contactmip.lvis.collect import model_by_name
    from contactmip.lvis.sample import make_sample
    config = _sample_config(args)
    cm, L = model_by_name(args.model)
    if len(args.x0) != cm.nx:
        raise InputError(f"--x0 has {len(args.x0)} values; the {cm.name} state has {cm.nx}: "
                         f"{' '.join(cm.state_names)}")
    x0 = cm.check_state(args.x0)
    lo, hi = np.r_[cm.q_lo, -cm.v_max], np.r_[cm.q_hi, cm.v_max]
    out = np.flatnonzero((x0 < lo) | (x0 > hi))
    if out.size:  # the MIQP's bounds (joint limits, the config's v_max): it would be infeasible
        i = int(out[0])
        raise InputError(f"--x0: {cm.state_names[i]} = {x0[i]:g} is outside the MIQP's bounds "
                         f"[{lo[i]:g}, {hi[i]:g}], so its problem has no solution")
    cm.check_penetration(x0)
    s = make_sample(cm, x0, config, L, key="cli")
    row = s.row()
    print(json.dumps({k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                      for k, v in row.items()}))
    return 0


def run_train(args) -> int:
    from contactmip.lvis.collect import executor
    from contactmip.lvis.dagger import DaggerConfig
    from contactmip.lvis.nets import TrainConfig
    from contactmip.lvis.run import RunConfig, RunDir, train
    nets = ("cost", "policy", "upper", "lower") if args.baselines else ("cost", "policy")
    model = _model_arg(args.model)
    cfg = RunConfig(model=model, seed=args.seed, sample=_sample_config(args),
                    dagger=DaggerConfig.for_model(model, **{
                        k: v for k, v in (("rollouts", args.rollouts), ("steps", args.steps))
                        if v is not None}),
                    train=TrainConfig.for_model(model, **{
                        k: v for k, v in (("epochs", args.epochs), ("batch_size", args.batch_size))
                        if v is not None}),
                    mirror=args.mirror, nets=nets, vary=tuple(args.vary))
    argtypes.writable_dir(args.out)
    run = RunDir(args.out, cfg)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops like Ctrl-C: committed data stays
    pool = executor(args.workers or 2, args.ray)
    print(f"run {run.path}: {pool.describe()}, {args.minutes:g} min", file=sys.stderr)
    summary = train(run, args.minutes, pool, progress=not args.quiet, iterations=args.iterations)
    if summary["partial"]:
        print(f"the budget ended inside {len(summary['partial'])} rollout(s); their samples are "
              f"kept and the same command continues them", file=sys.stderr)
    print(json.dumps(summary))
    return 0


def run_fit(args) -> int:
    from contactmip.lvis.run import RunDir, fit_round
    run = RunDir(args.run)
    if not run.dataset.samples():
        raise InputError(f"{run.path} has no samples yet; collect some with 'lvis train'")
    print(json.dumps(fit_round(run, args.epochs)))
    return 0


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run_eval(args) -> int:
    from contactmip.contact import MujocoOptions
    from contactmip.lvis.evaluate import check_engine, evaluate_model, evaluate_run, write_report
    engines = EVAL_ENGINES[args.engine]
    if args.mujoco_solref and "mujoco" not in engines:
        raise InputError("--mujoco-solref sets MuJoCo's contact; it needs --engine mujoco or both")
    try:
        mujoco = MujocoOptions(solref=tuple(args.mujoco_solref or MujocoOptions().solref))
    except InputError as err:
        raise InputError(f"--mujoco-solref: {err}") from None
    controllers = None if args.controllers is None else [EVAL_CONTROLLERS[c]
                                                         for c in args.controllers]
    if args.model is not None:
        for flag, given in (("--slice-samples", args.slice_samples is not None),
                            ("--mirror-averaged", args.mirror_averaged)):
            if given:
                raise InputError(f"{flag} needs a trained run's net; it applies with --run only")
        if controllers is None:
            raise InputError("--model evaluates controllers that need no trained run; name them "
                             "with --controllers (lqr, mpc-lqr)")
        model = _model_arg(args.model)
        from contactmip.lvis.collect import model_by_name
        model_by_name(model)  # an unknown model or a bad file: refused here
    else:
        from contactmip.lvis.run import RunDir
        from contactmip.lvis.shipped import resolve
        path = resolve(args.run)
        run = RunDir(path)
        if not run.checkpoint_path.exists():
            raise InputError(f"{args.run} has no trained nets yet (no checkpoint.pt); train first")
        model = run.config.model
        if args.wall_distance:  # a model without the parameter: refused before the grid's checks
            from contactmip.lvis.parametric import check_values
            check_values(model, "wall_distance", args.wall_distance)
    from contactmip.lvis.evaluate import (check_cells, check_controllers, grid_axes, protocol,
                                          run_controllers)
    protocol(model)  # a model file without an [evaluation] table: refused here
    check_cells(args.cells, grid_axes(model, args.grid).size)
    if args.model is not None:
        check_controllers(controllers, {})
    else:
        nets = run.nets()
        check_controllers(controllers or run_controllers(nets, args.mirror_averaged), nets)
    if args.onestep_time_limit is not None:
        _check_onestep_limit(model, controllers)
    for engine in engines:  # MuJoCo not installed: refused before any run
        check_engine(engine, model, mujoco)
    if args.model is None and (args.wall_distance or run.config.vary):
        return _eval_envs(args, run, engines, mujoco)
    if args.wall_distance:
        raise InputError("--wall-distance evaluates a trained run's nets; it applies with --run "
                         "only")
    argtypes.writable_dir(args.out)
    common = dict(grid=args.grid, workers=args.workers, seconds=args.seconds,
                  figures=not args.no_figures, engines=engines, mujoco=mujoco, cells=args.cells,
                  onestep_time_limit=args.onestep_time_limit)
    if args.model is not None:
        done = evaluate_model(model, args.out, controllers, **common)
    else:
        done = evaluate_run(path, args.out, controllers=controllers,
                            slice_samples=9 if args.slice_samples is None else args.slice_samples,
                            mirrored=args.mirror_averaged, **common)
    report = done.report
    if done.figures is not None:
        from contactmip.viz.lvis import all_figures
        report["figures"] = all_figures(done.figures, args.out)
        write_report(Path(args.out) / "eval.json", report)
    print(_engine_table(report["summary"]["engines"]))
    print(json.dumps(report["summary"]))
    return 0


def _check_onestep_limit(model: str, controllers) -> None:
    """--onestep-time-limit bounds the one-step MIQP; refuse it where no evaluated controller
    solves one (the LQR alone, or a model whose one step is solved by enumeration)."""
    from contactmip.lvis.collect import model_by_name
    from contactmip.lvis.controllers import one_step_solver
    from contactmip.lvis.evaluate import LQR_POLICY
    if controllers is not None and all(c == LQR_POLICY for c in controllers):
        raise InputError("--onestep-time-limit bounds the one-step MIQP of MPC + LQR and LVIS; "
                         "the LQR policy solves none")
    cm = model_by_name(model)[0]
    if one_step_solver(cm).method != "miqp":
        raise InputError(f"--onestep-time-limit bounds the one-step MIQP; the {cm.name}'s one "
                         f"step is solved exactly by enumerating its contact modes")


def _eval_envs(args, run, engines, mujoco) -> int:
    """``lvis eval`` across wall distances (thesis 5.5, :mod:`contactmip.lvis.parametric`) and,
    for a run that varies the distance, Fig. 5-14 (:mod:`contactmip.lvis.cutoff`)."""
    from contactmip.lvis import cutoff, parametric
    from contactmip.lvis.collect import LocalPool
    name = "wall_distance"
    if len(engines) != 1:
        raise InputError("--wall-distance evaluates on one engine: give --engine lcp or mujoco")
    if run.config.vary and name not in run.config.vary:
        raise InputError(f"{args.run} varies {', '.join(run.config.vary)}, not {name}")
    values = args.wall_distance or [run.config.env_defaults()[name]]
    parametric.check_values(run.config.model, name, values)  # before any run
    argtypes.writable_dir(args.out)
    seed = args.fig_seed if args.fig_seed is not None else int(np.random.SeedSequence().entropy
                                                                % 2**31)
    nets = run.nets()
    from contactmip.lvis.evaluate import CONTROLLERS, MIRRORED
    controllers = list(CONTROLLERS) + ([MIRRORED] if args.mirror_averaged else [])
    report = parametric.evaluate_envs(run, nets, name, values, args.grid, args.seconds,
                                      args.workers, controllers, engines[0], mujoco)
    parametric.write(report, args.out)
    wall = None
    if name in run.config.vary:
        print(f"Fig. 5-14 fresh samples: seed {seed}", file=sys.stderr)
        pool = LocalPool(args.workers)
        try:
            wall = cutoff.wall_figure(run, nets, pool, name, samples=args.fig_samples, seed=seed,
                                      fixed_net=_fixed_net(run.config.model))
        finally:
            pool.close()
        report["summary"]["fig5_14"] = cutoff.summary(wall)
        parametric.write(report, args.out)  # before the figures: a failed figure loses no number
    if not args.no_figures:
        from contactmip.viz.walls import env_figures
        report["figures"] = env_figures(report, args.out, wall)
    parametric.write(report, args.out)
    print(parametric.table(report["summary"]))
    if wall is not None:
        c = report["summary"]["fig5_14"]
        print(f"Fig. 5-14 cut-off: d = {c['slope']:.3f} |v| fitted on {c['cutoff_points']} "
              f"velocities (margin {c['margin']:g}); horizon line d = {c['horizon']:g} |v|")
    print(json.dumps(report["summary"]))
    return 0


def _fixed_net(model: str):
    """The cost net of the shipped run of ``model`` trained at the nominal environment (the
    thesis' black line in Fig. 5-14), None when there is none."""
    from contactmip.lvis import shipped
    from contactmip.lvis.run import RunDir
    if model not in shipped.names():
        return None
    run = RunDir(shipped.resolve(model))
    return None if run.config.vary else run.nets()["cost"]


def _engine_table(engines: dict) -> str:
    """Stabilised runs, mean cost and failed runs of each controller, engines side by side."""
    names = list(next(iter(engines.values()))["controllers"])
    head = ["controller"] + [f"{e}: {k}" for e in engines for k in ("stabilised", "mean cost",
                                                                     "failed")]
    rows = [[c] + [v for e in engines for v in _cells(engines[e]["controllers"][c])]
            for c in names]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(r, widths)) for r in [head, *rows])


def _cells(s: dict) -> list[str]:
    return [f"{s['stabilised']}/{s['runs']}", f"{s['mean_cost']:.4g}", str(s["failed"])]
