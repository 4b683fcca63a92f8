"""LVIS: learning from value-function intervals (thesis ch. 5).

``trajopt`` (the hybrid MPC problem of eq. 5.4 from one state, with simulated warm starts,
5.3.2), ``sample`` (one interval sample ``[J_lb, J_ub]`` of the cost-to-go from a partial
solve, 5.3.2), ``dataset`` (an append-only Parquet store of samples), ``nets`` (the cost-to-go
and policy nets and the interval hinge loss, 5.3.3, 5.3.6), ``controllers`` (the one-step
online controllers, 5.3.4, and the baselines of 5.4.1), ``dagger`` (choosing initial states by
DAgger, 5.3.5), ``collect`` (parallel tasks), ``run`` (a resumable training run in a
directory), ``evaluate`` (the grid protocol of 5.4.1 and 5.4.2 on the grid each model file
declares in its ``[evaluation]`` table), ``parametric`` (that grid at several values of an
environment parameter, 5.5), ``cutoff`` (Fig. 5-14: the learned cost over cart velocity and
wall distance, and its cut-off line), ``figure_data`` (the numbers its figures draw),
``capture`` (the zero-step capture region, Fig. 5-12), ``shipped`` (trained runs shipped with
their provenance). ``SampleConfig``, ``TrainConfig``, ``DaggerConfig`` and ``RunConfig`` may
change here alone; the models, their evaluation grids, plant and horizon rows come from
``contactmip.contact``, every solve from ``contactmip.mip``.
"""
