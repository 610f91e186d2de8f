# Every number of the study, each declared once in study/params/ (its type, unit and bounds;
# `python -m study.params` lists them). Every key is required and unknown keys are errors.
# Angles may be written as pi-expressions: pi/4, 3pi/4. Units: SI (m, kg, s, rad, N m).

study:
  record_wall_time: false  # false (default): wall_s is NaN and two clean repros are byte-identical;
                           # true: wall_s holds wall times [s], and runs then differ in wall_s (and the
                           # MCAP row summaries) only
  mcap: true               # write one MCAP log per paper-case run under data/mcap/

body:                      # the paper's values (section II.A); the convention is chosen per run
  L1: 0.36
  L2: 0.30
  L3: 0.20
  z1: 0.16
  z2: 0.13
  z3: 0.10
  m1: 2.07
  m2: 1.16
  m3: 0.54
  g: 9.81
  I1: 0.0                  # [kg m^2] inertia of each segment about its mass point (paper: point masses)
  I2: 0.0
  I3: 0.0
  c1: 0.0                  # [N m s/rad] viscous joint damping (paper: none)
  c2: 0.0
  c3: 0.0

ivp:
  rtol: 1.0e-12            # FMU internal integrator (DOP853) and the library runs (DOPRI5)
  atol: 1.0e-12
  check_rtol: 1.0e-10      # [-] convergence study: the corrected model again at these tolerances
  check_atol: 1.0e-10      # [rad, rad/s] (Table I end states at two tolerances, and the difference)
  dense_step: 1.0e-4       # [s] max |omega| comes from a re-run sampled this finely (dense output)
  conventions: [upright, hanging]
  ode45:                   # MATLAB ode45 defaults; minimum step 16 eps |t| as in MATLAB
    rtol: 1.0e-3
    atol: 1.0e-6
    scipy_rk45: true       # also run scipy's RK45 at these tolerances
    min_step_eps: 16       # [eps |t|] minimum step, in units of machine epsilon times |t| (MATLAB: 16)
  cases:                   # Table I, in the paper's order; grid linspace(t0, tf, n)
    I-1: {t0: 0, tf: 0.1, n: 100, theta0: [0, 0, 0], omega0: [1, 1, 1], paper: "Fig. 2A", figure: "2A"}
    I-2: {t0: 0, tf: 1.0, n: 100, theta0: [0, 0, 0], omega0: [1, 1, 1], paper: "Fig. 2B, truncated: unable to meet integration tolerances", figure: "2B"}
    I-3: {t0: 0, tf: 0.1, n: 100, theta0: [0, 0, 0], omega0: [0.1, 0.1, 0.1], paper: "Fig. 3A", figure: "3A"}
    I-4: {t0: 0, tf: 1.0, n: 100, theta0: [0, 0, 0], omega0: [0.1, 0.1, 0.1], paper: "Fig. 3B, truncated: unable to meet integration tolerances", figure: "3B"}

bvp:
  collocation_tol: 1.0e-6  # scipy solve_bvp tol (bvp4c analogue; MATLAB's default RelTol is 1e-3)
  max_nodes: 2000          # scipy's default is 1000 (verified Table II solutions use < 500)
  shooting_tol: 1.0e-10    # [rad, rad/s] Newton stops when every shooting residual (theta(tf)
                           # mismatch, continuity defects) is below this
  max_iter: 30             # Newton iterations (II-5 from the flat guess needs 14-16, the
                           # other II-1 branches 21-27)
  phases: [1, 2, 4, 8, 16, 32]  # the k* search: flat-guess (and collocation-seeded) shooting with
                           # k equal phases; k* = the smallest k that converges and verifies
  sample_interval: 0.01    # [s] largest spacing of the stored trajectory samples (every phase
                           # start is a sample; the paper's n points are the minimum)
  conventions: [upright, hanging]  # Table II is solved in both (paper: upright)
  hanging_phases: [1, 8, 32]  # the k* search set of the hanging convention (trimmed for time:
                           # from the flat guess no k of [1, 2, 4, 8, 16, 32] verifies II-2..II-6)
  workers: 2               # spawned processes; a task is one convention's rows with the same
                           # boundary angles (solved in tf order: continuation)
  convergence_factor: 100  # [-] the convergence study re-solves each row's reference solution
                           # with every solver and integration tolerance times this factor
  verification:            # what "verified" means (study/bvp/verify.py), also for grids_bvp
    rtol: 1.0e-12          # FMU (and library) tolerances of the phase-by-phase re-simulation
    atol: 1.0e-12
    threshold: 1.0e-6      # [-] a converged solution is verified when max(scaled continuity
                           # defect, boundary residual / theta_floor) is at most this
    max_growth: 2.0        # [-] lambda_max * T_phase <= this; lambda_max [1/s] the largest real
                           # eigenvalue of df/dy along the solution (>= 34.7 upright at rest)
    theta_floor: 1.0       # [rad] defect scale of an angle: max(this, max_t |theta_i|)
    omega_floor: 1.0       # [rad/s] defect scale of a rate: max(this, max_t |omega_i|)
  shooting:                # the phase integrations of single and multiple shooting (study/bvp/solvers.py)
    rtol: 1.0e-12          # DOPRI5 tolerances of each phase integration (compiled, per member);
    atol: 1.0e-12          # tight enough that a residual below shooting_tol is real
    max_steps: 5000        # accepted + rejected steps per phase integration (a Table II phase
                           # needs < 2000 at 1e-12; beyond that Newton explores a whipping branch)
    fd_step: 1.0e-6        # [-] relative forward-difference step of the shooting Jacobian
    singular_cond: 1.0e+14 # [-] a Newton matrix this ill-conditioned counts as singular
    max_update: 5.0        # [rad, rad/s] cap on one Newton update's largest component (trust
                           # radius: far excursions whip the arm to |omega| ~ 100 rad/s)
    line_search: 4         # backtracking reductions (each by a factor 4) before Newton gives up
  dense:                   # the piecewise shooting trajectory on the sample grid (DOPRI5)
    rtol: 1.0e-12
    atol: 1.0e-12
    max_steps: 60000       # accepted + rejected steps per sample interval
  branches:                # the search for distinct solutions of every row (study/bvp/runs.py)
    radius: 0.05           # [rad/s] omega(0) clustering radius (max norm) of one branch
    phases: [8]            # multiple shooting from every guess family at these k, those >= the
                           # row's flat-guess k* (trimmed for time from [8, 32]: k = 32 found no
                           # branch that k = 8 missed; k < k* failed from every family)
    continuation: true     # seed collocation from the previous row's branches (same angles,
                           # shorter tf), time-scaled to this row's tf
    conventions: [upright] # searched conventions (trimmed to the paper's: the search costs
                           # about as much as the whole table)
  guess: {theta: [0, 0, 0], omega: [1, 1, 1]}   # the paper's constant guess [rad, rad/s] of every
                           # case (a case may override it with guess_theta / guess_omega)
  guesses:                 # extra constant guess families of the branch search (collocation and
                           # multiple shooting at branches.phases)
    still: {theta: [0, 0, 0], omega: [0, 0, 0]}
    reverse: {theta: [0, 0, 0], omega: [-1, -1, -1]}
    line: {theta: [pi/8, pi/8, pi/8], omega: [pi/4, pi/4, pi/4]}
  cases:                   # Table II, in the paper's order; guess theta = 0, omega = 1 on n points
    II-1: {t0: 0, tf: 0.1, n: 100, theta0: [0, 0, 0], thetaf: [pi/4, pi/4, pi/4], paper: "Fig. 4", figure: "4"}
    II-2: {t0: 0, tf: 1, n: 100, theta0: [0, 0, 0], thetaf: [pi/4, pi/4, pi/4], paper: "Fig. 5", figure: "5"}
    II-3: {t0: 0, tf: 2, n: 100, theta0: [0, 0, 0], thetaf: [pi/4, pi/4, pi/4], paper: "Fig. 6", figure: "6"}
    II-4: {t0: 0, tf: 3, n: 100, theta0: [0, 0, 0], thetaf: [pi/4, pi/4, pi/4], paper: "No Solution (singular Jacobian)"}
    II-5: {t0: 0, tf: 1, n: 100, theta0: [0, 0, 0], thetaf: [pi/4, 3pi/4, pi], paper: "No Solution (singular Jacobian)"}
    II-6: {t0: 0, tf: 1, n: 100, theta0: [0, 0, 0], thetaf: [pi/4, 3pi/4, 3pi/4], paper: "Fig. 7", figure: "7"}
  search:                  # the branch search of study/bvp/search (issue 19): screened Sobol
                           # multistart over omega(0), deflation, continuation paths; every
                           # root polished by solve_shooting and verified like the rows above
    profile: quick         # quick: the seeded subset make repro runs; full: the whole search
                           # (dvc exp run -S bvp.search.profile=full; docs/study.md)
    conventions: [hanging] # the upright rows have their own branch search (bvp.branches)
    newton:                # the batched search Newton in normalized time tau = t / tf (every
                           # unknown in rad: theta and tf * omega); loose, polishing follows
      rtol: 1.0e-8         # DOPRI5 tolerances of its phase integrations (and their STMs)
      atol: 1.0e-8
      max_steps: 20000     # accepted + rejected steps per phase integration
      tol: 1.0e-5          # [rad] converged when every residual is below this (the polishing
                           # finishes; at rtol 1e-8 some II-5 roots stall at 1e-7..1e-6)
      max_iter: 25         # converged II-2 starts need a median of 7 (II-4: 22 from a
                           # coarse start; more iterations mostly feed starts that fail)
      max_update: 10.0     # [rad] cap on one step's largest component (trust radius)
      line_search: 6       # backtracking reductions by 4 before a member gives up
      max_omega: 100.0     # [rad/s] a member with |omega(0)| beyond this is abandoned
      singular_cond: 1.0e+12  # [-] a Jacobian this ill-conditioned stops the member
      deflation_power: 2.0 # p of the deflation operator prod_i (|w0 - r_i|^-p + sigma)
      deflation_shift: 1.0 # sigma
    continuation:          # pseudo-arclength continuation along tf / target / gravity paths
      step0: 0.1           # [rad] first arclength step (scaled unknowns and weight * lambda)
      step_min: 1.0e-3     # [rad] a curve whose step falls below this stops
      step_max: 1.0        # [rad]
      grow: 1.5            # [-] step factor after a corrector converging in <= fast_iter
      fast_iter: 3
      corrector_iter: 5    # Newton iterations per step before the step is halved
      max_correction: 1.0  # [-] a corrector moving farther than this times the step jumped
      max_steps: 150       # accepted + rejected steps per curve
      weight: 10.0         # [rad per unit lambda] of the arclength
      lambda_min: -0.5     # [-] the window of lambda a curve may explore (0 and 1: the path's
      lambda_max: 1.5      # end rows)
      fd_step: 1.0e-6      # [-] forward-difference step of dR/dlambda
    gravity_phase_time: 0.05  # [s] longest phase of a gravity homotopy: the upright arm grows
                           # errors like exp(34.7 t), so a 0.05 s phase amplifies them ~5.7x
    polish_phases: 8       # phases of the polishing solve_shooting (costs about as much as 1:
                           # 6k + 1 integrations of tf / k)
    paper: true            # also run the paper's guess (collocation) and the flat guess
    executor: local        # local (spawned processes) | dask (a LocalCluster)
    workers: 2
    profiles:
      quick:               # make repro: one screened multistart per row, no paths
        multistart:
          rows:            # per row: starts = screened Sobol points per seed (a power of 2),
                           # newton_starts = Newton from the best-screened, box [rad/s] =
                           # |omega_i(0)| <= box (II-5, II-6 roots lie at 48-95 rad/s). Trimmed
                           # for the make repro budget: with seed 19 each of II-1, -2, -3, -5,
                           # -6 gets >= 1 verified root (fewer starts or Newton starts lost
                           # II-3, II-5 or II-6); II-4 gets a token effort. The earlier quick
                           # settings (II-1 1024/16, II-2 and II-3 2048/32, II-5 and II-6
                           # 8192/64) found >= 1 root with each of seeds 1..10, in ~4x the time
            II-1: {starts: 256, newton_starts: 4, box: 80.0}
            II-2: {starts: 512, newton_starts: 8, box: 80.0}
            II-3: {starts: 1024, newton_starts: 8, box: 80.0}
            II-4: {starts: 256, newton_starts: 4, box: 80.0}
            II-5: {starts: 8192, newton_starts: 8, box: 80.0}
            II-6: {starts: 2048, newton_starts: 16, box: 80.0}
          select_radius: 3.0   # [rad/s] no two Newton starts closer than this (max norm)
          seeds: [19]      # Sobol scrambling seeds, one multistart each
          screen_rtol: 1.0e-5  # [-] screening integration (1e-4 and 1e-6 rank alike on II-2)
          deflation_rounds: 0  # deflated Newton rounds from the same starts
        paths: []          # kinds: tf, target, gravity, amplitude (study/bvp/search/paths.py)
      full:                # dvc exp run -S bvp.search.profile=full (docs/study.md: its recorded
                           # run, 27 min wall / 12 min CPU on this shared box at load 4-14).
                           # Per-row trials (one seed, no deflation) found 5, 17, 17, 1, 5, 8
                           # verified roots; deflation and the paths add the rest. One seed:
                           # more would add ~6 min CPU each (the quick profile's seed 19 is
                           # the independent second one that docs/study.md compares)
        multistart:
          rows:            # II-4: its one known root is slow (|omega0| < 8 rad/s) with a tiny
                           # basin; one box-50 multistart (seed 1) found it, no box-80 run did
            II-1: {starts: 32768, newton_starts: 256, box: 80.0}
            II-2: {starts: 32768, newton_starts: 256, box: 80.0}
            II-3: {starts: 32768, newton_starts: 256, box: 80.0}
            II-4: {starts: 32768, newton_starts: 256, box: 50.0}
            II-5: {starts: 32768, newton_starts: 256, box: 80.0}
            II-6: {starts: 32768, newton_starts: 256, box: 80.0}
          select_radius: 3.0
          seeds: [1]
          screen_rtol: 1.0e-5
          deflation_rounds: 1
        paths: [tf, target, gravity, amplitude]

report:
  dpi: 110                 # [dots per inch] the paper figures (Figs 2-7)
  grids_dpi: 100           # [dots per inch] the grid figures
  derivation_state: {theta: [0.3, -0.2, 0.5], omega: [1.0, -0.5, 2.0]}  # [rad, rad/s] where the
                           # derivation check compares the printed and corrected accelerations
  predictability_delta: 1.0e-6  # [rad, rad/s] middle column of the grids predictability table
  linear_regime: 1.0e-4    # [rad, rad/s] members with delta * growth below this count as linear
                           # when the grid report compares their growth with |Phi(T) d|

grids:                     # perturbation grids (study/grids; declared in study/params/grids.py)
  seed: 20240501           # numpy Generator seed; each (grid, case, convention) has its own stream
  executor: local          # local (spawned processes) | dask
  workers: 2
  dask_address: null       # a Dask scheduler address; null starts a LocalCluster (executor: dask)
  chunk: 512               # members per task (one compiled per-member DOPRI5 call)
  integrator: dopri5       # dopri5: per-member adaptive DOPRI5 with error control (compiled C,
                           # arm3.integrators.members); rk4: opt-in fixed step dt, NO error control
  rtol: 1.0e-10            # [-] member DOPRI5 tolerances (must be <= 1e-10); the predictability
  atol: 1.0e-10            # [rad, rad/s] horizon compares runs at these and 10x tighter ones
  max_steps: 100000        # accepted + rejected steps per output interval (DOPRI5)
  dt: 1.0e-3               # [s] RK4 step (integrator: rk4 only)
  output_interval: 0.01    # [s] recorded samples (deviation threshold times, curves)
  threshold: 0.1           # [rad] max |theta_i - theta_i,ref| that counts as diverged
  t_pred_rtols: [1.0e-12]  # [-] t_pred also from these rtol = atol (each against 10x tighter):
                           # the horizon belongs to an integrator and tolerance pair, so the
                           # report states its spread over the pairs (issue 19: 1e-10/1e-11
                           # parts ~0.4-0.8 s before 1e-12/1e-13)
  t_pred_integrators: [dopri5, dop853]  # the t_pred stage (study/grids/t_pred.py): t_pred of
                           # each at the grid's rtol and every t_pred_rtols pair, so the report
                           # states its range over integrators and tolerances; dopri5 = the
                           # grids' compiled members, dop853 = scipy's solve_ivp (~11 s CPU)
  cases: [I-1, I-2, I-3, I-4]
  conventions: [upright, hanging]
  ftle_horizons: [0.5, 1, 2, 5]   # [s]
  ftle_tol: 1.0e-12        # [-, mixed] rtol = atol of the variational DOPRI5 (and 10x tighter for
                           # the check column); cheap (compiled), so tighter than the members
  fmu_sample: 8            # members per grid re-run through Arm3.fmu (~1 s each over 5 s)
  fmu_tol: 1.0e-12         # FMU rtol = atol; the re-runs cover each grid's whole horizon
  agree: 1.0e-8            # [rad, rad/s] floor of the allowed |FMU - member| (see agree_factor)
  agree_factor: 10         # [-] allowed |FMU - member|(t) = agree + agree_factor * |member(tol) -
                           # member(tol/10)|(t), checked up to the member's own predictability horizon
  confidence: 0.95         # [-] level of the Wilson intervals on every "share diverged"
  mcap_members: 1          # MCAP logs per (grid, case, convention): worst (+ median, best if 2, 3) + the reference
  sample_salt: 99          # [-] second seed word of the FMU-sample draws (apart from member streams)
  curve_interval: 0.05     # [s] sample interval of the aggregated deviation curves (at least output_interval)
  mcap_interval: 0.05      # [s] frame interval of the grid MCAP logs (20 frames/s: small files)
  initial:                 # grid 1: y0 + delta * d, d random unit vectors of R^6
    horizon: 5.0
    deltas: {min: 1.0e-10, max: 1.0e-2, count: 9}
    directions: 72
  torque:                  # grid 2: +-amplitude on one joint, constant or a pulse
    horizon: 2.0
    amplitudes: {min: 1.0e-4, max: 1.0, count: 5}   # [N m]
    joints: [1, 2, 3]
    kinds: [constant, pulse]
    signs: [1, -1]
    pulse_start: 0.0       # [s]
    pulse_width: 0.1       # [s]
  body:                    # grid 3: each field scaled by 1 + rel * U(-1, 1)
    horizon: 2.0
    fields: [m1, m2, m3, L1, L2, L3, z1, z2, z3]
    rel: [0.01, 0.02, 0.05]
    samples: 192
  bvp:                     # grid 4: Table II with Tf and thetaf perturbed (study/grids/bvp_grid.py)
    cases: [II-1, II-2, II-3, II-4, II-5, II-6]
    tf: [0.1, 0.5, 1, 2, 3]            # [s]
    thetaf_deltas: [0, 0.01]           # [rad] perturbation of thetaf (seeded direction)
    phases: [1, 4, 32]                 # shooting phases (1 = single shooting; paper's remedy k > 1)
    shooting_tf: [1, 3]                # [s] horizons that also get shooting (seconds per solve)
    collocation_guesses: [[1, 1, 1], [0, 0, 0], [-1, -1, -1]]  # constant omega guesses [rad/s]
    shooting_guess_omega: [1, 1, 1]
    branch_tol: 0.05                   # [rad/s] omega(0) clustering radius
    n: 100                             # mesh points of each problem (collocation guess, output grid)

crosscheck:                # every Table I case through Arm3.fmu and both native FMUs (study/crosscheck)
  output_intervals: [1.0e-3, 1.0e-2]  # [s]
  torque: [0.2, -0.1, 0.05]           # [N m] shoulder, elbow, wrist, held in the forced runs
  reference_tol: 1.0e-12              # rtol = atol of the scipy DOP853 reference
  fmu_tol: null                       # the FMUs' rtol = atol; null: their default (1e-11)

viewer:                    # REPORT.md screenshots in Lichtblick (study/viewer); paths under data/mcap
  settle_s: 9.0            # [s] longest wait for the viewer's panels to settle (usually 2-3 s)
  load_s: 180.0            # [s] longest wait for the app to show the layout's 3D panel (5-60 s
                           # on this box, depending on its load)
  sample_tol: 1.0e-10      # [-] rtol = atol of the viewer's sample runs (make screenshots, browser test)
  log:                     # how every MCAP file shows its run (study/io/scene.py; the ivp, bvp,
                           # grids, ocp and models stages write MCAP files with these)
    max_rate_hz: 59.0      # [1/s] most frames per simulated second on every topic (Lichtblick
                           # flags a topic above 60 Hz)
    wall_fps: 30.0         # [1/s] most 3D frames per wall-clock second at the file's speed
    speeds: [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 0.8, 1.0, 2.0, 3.0, 5.0]  # Lichtblick's speed menu
    play_s: [4.0, 40.0]    # [s] shortest and longest wall-clock playback of a whole run
    turn_rate: 2pi         # [rad/s] the fastest segment turns at most this on the wall clock
    trail_s: 1.5           # [s] wall-clock seconds of recent hand path in the trail
    trail_points: 40       # [-] most points of one trail
    max_turn_deg: 15.0     # [deg] largest joint turn between two trail points (issue 20)
    max_insert: 64         # [-] most trail points interpolated between two samples
    fovy_deg: 45.0         # [deg] the camera's vertical field of view
    aspect_min: 1.0        # [-] narrowest 3D panel (width / height) the framing fits
    margin: 0.08           # [-] fraction of the framed box kept free on each side
    min_view_m: 0.6        # [m] smallest framed extent (a nearly still short segment)
    grid_cell_m: 0.1       # [m] cell of the grid drawn in the arm's plane
  runs:                    # one per family (REPORT.md); failed BVP runs write no MCAP, so the bvp
    - ivp/I-2_corrected_hanging_fmu.mcap   # one is a verified run (the paper's Fig. 6)
    - bvp/II-3_upright_paper_collocation_k1_paper.mcap
    - grids/initial_I-3_upright_reference.mcap
    - grids/torque_I-2_hanging_worst.mcap
    - grids/body_I-2_upright_worst.mcap
    - ocp/throw_paper_hanging.mcap

ocp:                       # optimal movements (study/ocp; declared in study/params/ocp.py)
  ipopt: {tol: 1.0e-9, max_iter: 3000}   # IPOPT (CasADi's bundled build, MUMPS, 1 thread)
  round_digits: 9          # [significant digits] of every stored float (IPOPT is deterministic at
                           # fixed options and threads; rounding guards the last bits across hosts)
  workers: 2               # spawned processes, one problem (with its refinement) per task
  executor: local          # local (spawned processes) | dask (a LocalCluster of `workers`)
  adult:                   # the anthropometric adult
    height: 1.80           # [m]
    mass: 80.0             # [kg]
    table: de_leva_male    # de Leva 1996, Table 4 (hand: wrist to middle fingertip, the model's
                           # L3); "winter": Winter 2009 with the hand's COM and gyration from de
                           # Leva's fingertip row (docs/anthropometry_sources.md)
  throw:                   # maximum-range throw, hanging convention, start at rest
    bodies: [paper, adult]
    theta0: [-0.8, 1.2, 0.2]         # [rad] cocked: shoulder extended, elbow flexed, wrist extended
    # Joint strength per direction (docs/throw_literature.md, section 4; tau_i > 0 flexes joint i),
    # each value's source beside it (the report cites them per direction).
    tau_flexion: [90.0, 62.0, 12.2]     # [N m] shoulder, elbow, wrist
    tau_extension: [112.0, 54.0, 7.1]   # [N m] shoulder, elbow, wrist
    flexion_sources:
      - "isometric at 0 deg, 26 young men; 'Dynamic shoulder flexion strength for use in occupational risk analysis', values checked, authors not"
      - "concentric isokinetic 0.78 N m/kg at 80 kg, 199 men; Lategan & Kruger 2003"
      - "peak isometric, 10 men; Delp, Grierson & Buchanan 1996, J Biomech 29:1371"
    extension_sources:
      - "derived, 5/4 x flexion from the isokinetic extension:flexion ratio 5:4; Arch Phys Med Rehabil 1985 66:384, usually cited as Ivey et al."
      - "concentric isokinetic 0.67 N m/kg at 80 kg, 199 men; Lategan & Kruger 2003"
      - "peak isometric, 10 men; Delp, Grierson & Buchanan 1996, J Biomech 29:1371"
    shoulder: [-1.0, pi]             # [rad] theta1 (extension 57 deg .. full flexion)
    elbow: [0.0, 2.6]                # [rad] theta2 - theta1 (straight .. 150 deg flexion)
    wrist: [-1.2, 1.4]               # [rad] theta3 - theta2 (extension 70 deg .. flexion 80 deg)
    release: [0.1, 0.5]              # [s] interval of the free release time T
    shoulder_height: 1.4             # [m] shoulder above the ground (standing adult; the ball lands there)
    clearance: 0.05                  # [m] the ball leaves the hand at least this high above the ground
    effort_weight: 1.0e-5            # [m/(N^2 m^2 s)] regularisation weight of int |tau|^2 dt
    intervals: 40                    # control intervals (= FMU communication steps)
    substeps: 8                      # level-0 steps of ocp.refine.schemes[0] per interval
    flight_steps: 20                 # RK4 steps of the ball's flight inside the NLP (checked by DOP853)
    ball:                            # a baseball (docs/throw_literature.md, section 5)
      mass: 0.145                    # [kg] Official Baseball Rules 3.01: 5 to 5 1/4 oz (141.7-148.8 g)
      grip: 0.65                     # [-] centre at 0.65 L3 from the wrist: knuckle III (de Leva 1996
                                     # WJC-MET3 / WJC-DAC3 = 86.2 / 187.9 = 0.46) plus the ball's radius
                                     # (0.037 m / 0.19 m = 0.19); assumed, not measured
      diameter: 0.0737               # [m] rule 3.01: circumference 9 to 9 1/4 in (7.28-7.48 cm)
      drag_coefficient: 0.33         # [-] Nathan & Young 2020 (FanGraphs): 0.01 is about 3 % of C_d
      air_density: 1.225             # [kg/m^3] ISO 2533 standard atmosphere, sea level, 15 C
    vacuum_row: false                # also optimise the same throw in vacuum (C_d = 0) as a comparison
                                     # row (true in the full profile; every row already carries the
                                     # same release flown in vacuum, range_vacuum)
    multistart:                      # seeded, deterministic; full profile:
                                     #   dvc exp run -S ocp.throw.multistart.starts=50 -S ocp.throw.vacuum_row=true
      starts: 1                      # per body: the fresh-clone budget (measured: 1 start, no vacuum
                                     # row 204 s CPU for the stage; 3 starts + vacuum rows 456 s)
      seed: 20261221                 # start i draws from numpy default_rng([seed, i])
      within: 0.001                  # [-] share of starts within 0.1 % of the best objective
      distinct: 1.0e-4               # [-] optima closer than this relative objective are one
    release_offsets: [0.001, 0.002, 0.005]   # [s] release-timing sensitivity T +- each
  reach:                   # minimum-effort reaches, Table II boundary postures at rest
    cases: [II-1, II-2, II-3, II-4, II-5, II-6]
    conventions: [hanging, upright]
    intervals: 30                    # control intervals
    max_substep: 0.008               # [s] level 0: ceil(h / max_substep) steps per interval
    elbow: [-0.2, 2.6]               # [rad] theta2 - theta1 (a little hyperextension allowed)
    wrist: [-1.2, 1.4]               # [rad] theta3 - theta2
    omega_max: 20.0                  # [rad/s] bound on every |omega_i|
  refine:                  # error-driven mesh refinement of every hanging problem (study/ocp/runs.py)
    schemes: [rk4, rk8]              # fixed-step scheme of level 0, 1, ... (the last repeats):
                                     # RK4 finds the optimum cheaply, then DOP853's order-8
                                     # propagator (II-6's controls, end error: RK8 x16 substeps
                                     # 1.7e-7 rad, RK4 x32 7.5e-5)
    levels: 5                        # at most this many solves per problem, each warm-started from
                                     # the last; an interval's substeps grow where its defect
                                     # (compiled DOPRI5, 1e-13) exceeds its share of the goal
    stop_fraction: 0.1               # [-] goal = this x replay.target: stop when the FMU replay and
                                     # the DOP853 re-integration both differ by less
    max_substeps: 256                # cap on one interval's substeps
    defect_tol: 1.0e-13              # [-] rtol = atol of the interval defects (compiled DOPRI5)
  replay:                  # every optimal control replayed through Arm3.fmu
    fmu_tol: 1.0e-12                 # Arm3.fmu (DOP853) rtol = atol
    reint_tol: 1.0e-12               # [-] rtol = atol of the scipy DOP853 re-integration of each optimum
    target: 1.0e-6                   # [rad] required max |theta_FMU(T) - theta_OCP(T)| (hanging)
    upright_delta: 1.0e-8            # [rad] initial-angle offset of the upright divergence replay
    ftle_horizon: 0.5                # [s] horizon of that divergence rate and of the FTLE (the
                                     # first node at or after it; the whole reach if shorter)
    ftle_tol: 1.0e-7                 # [-] rtol = atol of the FTLE's variational DOPRI5 (two digits
                                     # suffice; 1e-9 cost ~40 s of the stage)
    dense_spacing: 1.0e-3            # [s] path constraints re-checked on DOP853 dense output at most this apart
    angle_tol: 0.00174533            # [rad] = 0.1 deg allowed joint-limit violation between nodes
    bound_tol: 0.001                 # [-] = 0.1 % allowed torque-bound violation
    dense_levels: 2                  # at most this many warm re-solves, each doubling the substeps
                                     # (where the path constraints are imposed) of every interval
                                     # whose dense joint-limit excess passes angle_tol
  paper_body_source: "Drillis, Contini & Bluestein 1964, Artificial Limbs 8(1):44-66, the paper's ref. [5], which prints the volume as 25"
  closed_loop:             # Arm3Native + Arm3TrackerNative (data/ssp/throw.ssp), the throw of `body`
    body: adult
    Kp: [50.0, 25.0, 1.0]            # [N m/rad] shoulder, elbow, wrist (4x higher gains amplify
                                     # perturbations through the one-step delay)
    Kd: [2.0, 1.0, 0.05]             # [N m s/rad]
    match_tol: 0.01                  # [-] required relative |closed loop - OCP| of speed and range
    seed: 20261215                   # numpy Generator seed of the sensitivity members
    body_fields: [m1, m2, m3, L1, L2, L3, z1, z2, z3]   # each scaled by 1 + rel U(-1, 1)
    body_rel: [0.01, 0.02, 0.05]     # [-]
    body_samples: 6                  # members per rel
    torque_amplitudes: [1.0]         # [N m] six constant disturbances A u / max|u|, u ~ U(-1, 1)^3
    initial_deltas: [1.0e-3]         # [rad, rad/s] |y0 perturbation| (random directions of R^6)
    initial_samples: 6
    seeds: 5                         # seeds of every group: seed s draws from default_rng([seed, s])
    confidence: 0.95                 # [-] t-interval of each mean spread across the seeds
    check_delta: 1.0e-2              # [rad, rad/s] |y0 offset| of the feedback check: the SSP file
                                     # re-run in libcosim from an offset start (off the reference)

  muscles:                 # the muscle-driven throw (study/ocp/muscle_throw.py, stage ocp_muscles); the
                           # start posture, ranges, release interval and ball are ocp.throw's
    muscle_set: models/muscles/arm_planar.yaml   # 18 De Groote-Fregly muscles (docs/muscles.md)
    tendon: rigid            # rigid | as_set. The set's explicit compliant tendons are stiff for RK4
                             # substeps: Jacobian eigenvalues to -3.5e3 1/s at a_min (RK4 needs h <=
                             # 0.8 ms) against -6.7e2 1/s rigid (measured; docs/ocp.md)
    body: adult              # the muscle set is adult male data (OpenSim arm26, Holzbaur 2005)
    effort_weight: 1.0e-3    # [m/s] weight of int sum_m e_m^2 dt (assumed: ~1e-2 m of a 20 m throw)
    intervals: 20            # control intervals, excitations piecewise constant (the budget: 40
                             # intervals took 2x the CPU per iteration and more iterations)
    substeps: 4              # RK4 steps per interval: h/4 <= 6.25 ms, inside RK4's stability limit
                             # 2.78/|lambda| = 7.5 ms (|lambda| <= 369 1/s over 300 random states of
                             # the arm with the ball; measured)
    hessian: limited-memory  # IPOPT quasi-Newton: the exact Hessian of the 24-state step compiles for
                             # 218 s (32 MB of C) and costs 2 s CPU per iteration (measured)
    history: 50              # limited_memory_max_history: 132 iterations, 35 s CPU (IPOPT's default 6
                             # crawled: 0.007 m of range per iteration at the start; measured)
    max_iter: 3000           # IPOPT max_iter of the muscle throw
    multistart:              # seeded, deterministic; full profile:
                             #   dvc exp run -S ocp.muscles.multistart.starts=50
      starts: 1              # the default (budget; measured 1 start 35-39 s CPU, 36-41 s wall at load 2-4;
                             # 2 starts 179 s CPU, 213 s wall: start 1 took 520 iterations)
      seed: 20261222         # start i draws from numpy default_rng([seed, i])
      within: 0.001          # [-] share of starts within 0.1 % of the best objective
      distinct: 1.0e-4       # [-] optima closer than this relative objective are one
    ssp:                     # data/ssp/throw_muscles.ssp: Arm3Native + ArmMuscles + ArmMusclesController
      step: 1.0e-3           # [s] largest communication step (the OCP interval split evenly)
      Kp: [0.5, 0.5, 0.2]    # [1/rad] excitation per rad of joint-angle error (assumed)
      Kd: [0.02, 0.02, 0.01] # [s/rad] excitation per rad/s of joint-rate error (assumed)
      match_tol: 0.01        # [-] required relative |SSP release speed - OCP| (issue 18)
      fmu_tol: 1.0e-10       # [-] rtol = atol of Arm3Native's and ArmMuscles' integrators

  literature:              # published values beside the model's (docs/throw_literature.md); units:
                           # ball_speed [m/s], *_rate [deg/s], *_torque [N m]
    kageyama2014:
      {quantity: ball_speed, low: 33.3, high: 37.4, comparable: true, status: checked,
       task: "30 collegiate pitchers, full-body overarm pitch", measured: "ball release speed (group means)",
       source: "Kageyama et al. 2014, J Sports Sci Med 13:742"}
    burkett2017:
      {quantity: ball_speed, low: 12.8, high: 12.9, comparable: false, status: checked,
       task: "29 men, seated throw of a 1-kg ball", measured: "ball release speed (means)",
       source: "Burkett et al. 2017, Sports Eng 20:163"}
    pappas1985_elbow:
      {quantity: elbow_rate, low: 4595, high: 4595, comparable: true, status: secondary,
       task: "15 major-league pitchers, cinematography", measured: "peak elbow extension velocity (mean)",
       source: "Pappas, Zawacki & Sullivan 1985, Am J Sports Med 13:216 (attribution inferred)"}
    fleisig1995_elbow:
      {quantity: elbow_rate, low: 2100, high: 2700, comparable: true, status: unverified,
       task: "pitchers, marker-based (as quoted in issue 18)", measured: "peak elbow extension velocity",
       source: "Fleisig et al. 1995, Am J Sports Med 23:233 (not read here)"}
    pappas1985_shoulder:
      {quantity: shoulder_rate, low: 6180, high: 6180, comparable: false, status: secondary,
       task: "15 major-league pitchers, cinematography", measured: "humeral internal rotation (not sagittal)",
       source: "Pappas, Zawacki & Sullivan 1985, Am J Sports Med 13:216 (attribution inferred)"}
    burkett2017_shoulder:
      {quantity: shoulder_rate, low: 275, high: 367, comparable: false, status: checked,
       task: "29 men, seated throw of a 1-kg ball", measured: "shoulder internal rotation, arm acceleration",
       source: "Burkett et al. 2017, Sports Eng 20:163"}
    kaizu2018_shoulder:
      {quantity: shoulder_torque, low: 31, high: 31, comparable: false, status: checked,
       task: "19 amateur pitchers, inverse dynamics", measured: "peak shoulder internal-rotation torque",
       source: "Kaizu, Watanabe & Yamaji 2018, J Phys Ther Sci 30:223"}
    kaizu2018_elbow:
      {quantity: elbow_torque, low: 26, high: 26, comparable: false, status: checked,
       task: "19 amateur pitchers, inverse dynamics", measured: "peak elbow varus torque",
       source: "Kaizu, Watanabe & Yamaji 2018, J Phys Ther Sci 30:223"}
    delp1996_wrist:
      {quantity: wrist_torque, low: 7.1, high: 12.2, comparable: true, status: secondary,
       task: "10 men, isometric strength", measured: "peak wrist extension (7.1) and flexion (12.2) torque",
       source: "Delp, Grierson & Buchanan 1996, J Biomech 29:1371"}
# Model files (study.models, stage `models`): each through its native FMU, a Table-I-like run
# per convention (the file's start angles, every rate omega0), energy drift, an MCAP log.
models:
  files: [models/arm3.yaml, models/double_pendulum.yaml, models/arm4_trunk.yaml, models/trunk_two_arms.yaml]
  conventions: [upright, hanging]
  omega0: 1.0          # [rad/s] every segment's start rate (Table I case I-2's)
  tf: 2.0              # [s]
  output_interval: 0.01  # [s] communication step
  tol: 1.0e-11         # rtol = atol of the FMUs' DOP853 (their default)
  fmi: 3
