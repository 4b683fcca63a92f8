"""The user's doors: every `contactmip ...` command and the demo, one module per command.

Each command parses its flags (types from :mod:`.argtypes`, refused before any computation),
calls the domain packages, then :mod:`contactmip.viz` to draw what they returned.

    cli         the dispatcher: ``contactmip COMMAND`` / ``python -m contactmip``; a typed error
                ends as one stderr line and exit code 2
    argtypes    argparse types shared by the commands (positive numbers, gaps, writable folders)
    mip         ``mip solve FILE``: contactmip.mip.io.read_model, contactmip.mip.solve
    iris        ``iris``: contactmip.geometry (worlds, auto_seed, iris), viz.iris
    terrain     ``terrain``: contactmip.geometry (heightmap, terrain_regions), viz.iris
    footsteps   ``footsteps``: contactmip.footsteps.plan_footsteps, viz.footsteps
    uav         ``uav``: contactmip.uav (plan, smooth, plan_faces, flat_state), viz.uav
    simulate    ``simulate``: contactmip.contact (models, lqr, Simulator), viz.contact
    lvis        ``lvis train | fit | eval | sample``: contactmip.lvis (run, evaluate), viz.lvis
    demo        ``demo``: a small MIQP (contactmip.mip), then the commands above in turn
    precompile  ``python -m contactmip.app.precompile``: contactmip.mip.bnb.warmup, run by
                ``make install`` so a fresh installation's first solve does not compile kernels
"""
