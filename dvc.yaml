# The study. `make repro` validates params.yaml (python -m study.params) and runs `dvc repro`.
# Every stage is `python -m study.stages.<name> ...paths...`. Its deps: fmu_src (the model and
# the FMUs), study/params as a whole (every stage validates all of params.yaml), each other
# study module it imports and each report template it reads, file by file (a report template
# is a dep of its study's report stage only), and its data inputs; tests/study/test_layout.py
# derives the imports and fails on a missing or unused dep (`python -m tests.study.test_layout`
# prints them). Its `params` are the params.yaml sections it reads.
stages:
  fmu:
    cmd: python -m study.stages.fmu --out-dir data/fmu
    deps:
      - fmu_src
      - study/__init__.py
      - study/stages/__init__.py
      - study/stages/fmu.py
    outs:
      - data/fmu/Arm3.fmu
      - data/fmu/Arm3Native_fmi2.fmu
      - data/fmu/Arm3Native_fmi3.fmu

  crosscheck:
    cmd: >-
      python -m study.stages.crosscheck params.yaml --fmu-dir data/fmu
      --table data/tables/fmu_crosscheck.parquet
    deps:
      - fmu_src
      - study/__init__.py
      - study/crosscheck/__init__.py
      - study/crosscheck/runs.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/params
      - study/stages/__init__.py
      - study/stages/crosscheck.py
      - data/fmu/Arm3.fmu
      - data/fmu/Arm3Native_fmi2.fmu
      - data/fmu/Arm3Native_fmi3.fmu
    params:
      - study
      - body
      - ivp.cases
      - ivp.conventions
      - crosscheck
    outs:
      - data/tables/fmu_crosscheck.parquet

  crosscheck_report:
    cmd: >-
      python -m study.stages.crosscheck_report --table data/tables/fmu_crosscheck.parquet
      --out data/report_crosscheck
    deps:
      - fmu_src
      - study/__init__.py
      - study/crosscheck/__init__.py
      - study/crosscheck/report.md
      - study/crosscheck/report.py
      - study/crosscheck/runs.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/params
      - study/report/__init__.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/crosscheck_report.py
      - data/tables/fmu_crosscheck.parquet
    outs:
      - data/report_crosscheck

  ivp:
    cmd: >-
      python -m study.stages.ivp params.yaml --fmu data/fmu/Arm3.fmu
      --table data/tables/ivp.parquet --traj data/tables/ivp_trajectories.parquet
      --mcap data/mcap/ivp --plots data/plots/ivp --metrics data/metrics/ivp.json
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/io/provenance.py
      - study/ivp/__init__.py
      - study/ivp/evidence.py
      - study/ivp/runs.py
      - study/params
      - study/stages/__init__.py
      - study/stages/ivp.py
      - data/fmu/Arm3.fmu
    params:
      - viewer.log
      - study
      - body
      - ivp
    outs:
      - data/tables/ivp.parquet
      - data/tables/ivp_trajectories.parquet
      - data/mcap/ivp
      - data/plots/ivp:
          cache: false
    metrics:
      - data/metrics/ivp.json:
          cache: false

  ivp_report:
    cmd: >-
      python -m study.stages.ivp_report params.yaml --ivp data/tables/ivp.parquet
      --traj data/tables/ivp_trajectories.parquet --out data/report_ivp
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/ivp/__init__.py
      - study/ivp/evidence.py
      - study/ivp/figures.py
      - study/ivp/report.md
      - study/ivp/report.py
      - study/ivp/runs.py
      - study/params
      - study/report/__init__.py
      - study/report/markdown.py
      - study/report/plots.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/ivp_report.py
      - data/tables/ivp.parquet
      - data/tables/ivp_trajectories.parquet
    params:
      - body
      - ivp.cases
      - report.dpi
      - report.derivation_state
    outs:
      - data/report_ivp

  bvp:
    cmd: >-
      python -m study.stages.bvp params.yaml --fmu data/fmu/Arm3.fmu
      --table data/tables/bvp.parquet --branches data/tables/bvp_branches.parquet
      --traj data/tables/bvp_trajectories.parquet
      --mcap data/mcap/bvp --metrics data/metrics/bvp.json
    deps:
      - fmu_src
      - study/__init__.py
      - study/bvp/__init__.py
      - study/bvp/runs.py
      - study/bvp/solvers.py
      - study/bvp/tables.py
      - study/bvp/verify.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/io/provenance.py
      - study/ivp/__init__.py
      - study/ivp/evidence.py
      - study/params
      - study/stages/__init__.py
      - study/stages/bvp.py
      - data/fmu/Arm3.fmu
    params:
      - viewer.log
      - study
      - body
      - bvp
    outs:
      - data/tables/bvp.parquet
      - data/tables/bvp_branches.parquet
      - data/tables/bvp_trajectories.parquet
      - data/mcap/bvp
    metrics:
      - data/metrics/bvp.json:
          cache: false

  bvp_search:
    cmd: >-
      python -m study.stages.bvp_search params.yaml --fmu data/fmu/Arm3.fmu
      --bvp data/tables/bvp.parquet --bvp-traj data/tables/bvp_trajectories.parquet
      --table data/tables/bvp_search.parquet
      --branches data/tables/bvp_search_branches.parquet
      --effort data/tables/bvp_search_effort.parquet
      --traj data/tables/bvp_search_trajectories.parquet
      --metrics data/metrics/bvp_search.json
    deps:
      - fmu_src
      - study/__init__.py
      - study/bvp/__init__.py
      - study/bvp/runs.py
      - study/bvp/search/__init__.py
      - study/bvp/search/candidates.py
      - study/bvp/search/continuation.py
      - study/bvp/search/homotopy.py
      - study/bvp/search/multistart.py
      - study/bvp/search/newton.py
      - study/bvp/search/paths.py
      - study/bvp/search/run.py
      - study/bvp/search/verdicts.py
      - study/bvp/solvers.py
      - study/bvp/tables.py
      - study/bvp/verify.py
      - study/grids/__init__.py
      - study/grids/executors.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/ivp/__init__.py
      - study/ivp/evidence.py
      - study/params
      - study/stages/__init__.py
      - study/stages/bvp_search.py
      - data/fmu/Arm3.fmu
      - data/tables/bvp.parquet
      - data/tables/bvp_trajectories.parquet
    params:
      - study
      - body
      - bvp
    outs:
      - data/tables/bvp_search.parquet
      - data/tables/bvp_search_branches.parquet
      - data/tables/bvp_search_effort.parquet
      - data/tables/bvp_search_trajectories.parquet
    metrics:
      - data/metrics/bvp_search.json:
          cache: false

  bvp_report:
    cmd: >-
      python -m study.stages.bvp_report params.yaml --bvp data/tables/bvp.parquet
      --traj data/tables/bvp_trajectories.parquet --search data/tables/bvp_search.parquet
      --search-branches data/tables/bvp_search_branches.parquet
      --search-effort data/tables/bvp_search_effort.parquet --out data/report_bvp
    deps:
      - fmu_src
      - study/__init__.py
      - study/bvp/__init__.py
      - study/bvp/figures.py
      - study/bvp/report.md
      - study/bvp/report.py
      - study/bvp/search/__init__.py
      - study/bvp/search/report.md
      - study/bvp/search/section.py
      - study/bvp/search/verdicts.py
      - study/bvp/solvers.py
      - study/bvp/tables.py
      - study/bvp/verify.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/params
      - study/report/__init__.py
      - study/report/markdown.py
      - study/report/plots.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/bvp_report.py
      - data/tables/bvp.parquet
      - data/tables/bvp_trajectories.parquet
      - data/tables/bvp_search.parquet
      - data/tables/bvp_search_branches.parquet
      - data/tables/bvp_search_effort.parquet
    params:
      - bvp.cases
      - bvp.verification
      - bvp.search
      - report.dpi
    outs:
      - data/report_bvp

  grids:
    cmd: >-
      python -m study.stages.grids params.yaml --fmu data/fmu/Arm3.fmu
      --tables data/tables/grids --ftle data/tables/ftle.parquet
      --mcap data/mcap/grids --metrics data/metrics/grids.json
    deps:
      - fmu_src
      - study/__init__.py
      - study/grids/__init__.py
      - study/grids/checks.py
      - study/grids/engine.py
      - study/grids/executors.py
      - study/grids/fmu_job.py
      - study/grids/ftle.py
      - study/grids/mcap.py
      - study/grids/members.py
      - study/grids/run.py
      - study/grids/tables.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/io/provenance.py
      - study/params
      - study/stages/__init__.py
      - study/stages/grids.py
      - data/fmu/Arm3.fmu
    params:
      - viewer.log
      - study
      - body
      - ivp.cases
      - grids
    outs:
      - data/tables/grids
      - data/tables/ftle.parquet
      - data/mcap/grids
    metrics:
      - data/metrics/grids.json:
          cache: false

  grids_bvp:
    cmd: >-
      python -m study.stages.grids_bvp params.yaml --fmu data/fmu/Arm3.fmu
      --table data/tables/grids_bvp.parquet --metrics data/metrics/grids_bvp.json
    deps:
      - fmu_src
      - study/__init__.py
      - study/bvp/__init__.py
      - study/bvp/solvers.py
      - study/bvp/tables.py
      - study/bvp/verify.py
      - study/grids/__init__.py
      - study/grids/bvp_grid.py
      - study/grids/engine.py
      - study/grids/executors.py
      - study/grids/members.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/params
      - study/stages/__init__.py
      - study/stages/grids_bvp.py
      - data/fmu/Arm3.fmu
    params:
      - study
      - body
      - bvp
      - grids
    outs:
      - data/tables/grids_bvp.parquet
    metrics:
      - data/metrics/grids_bvp.json:
          cache: false

  t_pred:
    cmd: >-
      python -m study.stages.t_pred params.yaml --table data/tables/t_pred.parquet
      --metrics data/metrics/t_pred.json
    deps:
      - fmu_src
      - study/__init__.py
      - study/grids/__init__.py
      - study/grids/checks.py
      - study/grids/engine.py
      - study/grids/executors.py
      - study/grids/fmu_job.py
      - study/grids/members.py
      - study/grids/t_pred.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/params
      - study/stages/__init__.py
      - study/stages/t_pred.py
    params:
      - study
      - body
      - ivp.cases
      - grids
    outs:
      - data/tables/t_pred.parquet
    metrics:
      - data/metrics/t_pred.json:
          cache: false

  grids_report:
    cmd: >-
      python -m study.stages.grids_report params.yaml --tables data/tables/grids
      --ftle data/tables/ftle.parquet --bvp data/tables/grids_bvp.parquet
      --metrics data/metrics/grids.json --bvp-metrics data/metrics/grids_bvp.json
      --t-pred data/tables/t_pred.parquet --out data/report_grids
    deps:
      - fmu_src
      - study/__init__.py
      - study/grids/__init__.py
      - study/grids/figures.py
      - study/grids/report.md
      - study/grids/report.py
      - study/grids/t_pred_report.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/params
      - study/report/__init__.py
      - study/report/markdown.py
      - study/report/plots.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/grids_report.py
      - data/tables/grids
      - data/tables/ftle.parquet
      - data/tables/grids_bvp.parquet
      - data/metrics/grids.json
      - data/metrics/grids_bvp.json
      - data/tables/t_pred.parquet
    params:
      - grids
      - bvp.verification.threshold
      - report
    outs:
      - data/report_grids

  ocp:
    cmd: >-
      python -m study.stages.ocp params.yaml --fmu data/fmu/Arm3.fmu
      --native-fmu data/fmu/Arm3Native_fmi2.fmu
      --table data/tables/ocp.parquet --traj data/tables/ocp_trajectories.parquet
      --refine data/tables/ocp_refine.parquet
      --tracker data/fmu/Arm3Tracker.fmu --native-tracker data/fmu/Arm3TrackerNative.fmu
      --ssp data/ssp/throw.ssp --closed-loop data/tables/ocp_closed_loop.parquet
      --sensitivity data/tables/ocp_sensitivity.parquet
      --robustness data/tables/ocp_robustness.parquet --mcap data/mcap/ocp
      --multistart data/tables/ocp_multistart.parquet --release data/tables/ocp_release.parquet
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/grids/__init__.py
      - study/grids/executors.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/ocp/__init__.py
      - study/ocp/ball.py
      - study/ocp/cosim.py
      - study/ocp/dense.py
      - study/ocp/kernels.py
      - study/ocp/robustness.py
      - study/ocp/runs.py
      - study/ocp/ssp_run.py
      - study/ocp/throw.py
      - study/ocp/transcription.py
      - study/params
      - study/stages/__init__.py
      - study/stages/ocp.py
      - data/fmu/Arm3.fmu
      - data/fmu/Arm3Native_fmi2.fmu
    params:
      - viewer.log
      - study
      - body
      - bvp.cases
      - ocp
    outs:
      - data/tables/ocp.parquet
      - data/tables/ocp_trajectories.parquet
      - data/tables/ocp_refine.parquet
      - data/tables/ocp_closed_loop.parquet
      - data/tables/ocp_sensitivity.parquet
      - data/tables/ocp_robustness.parquet
      - data/tables/ocp_multistart.parquet
      - data/tables/ocp_release.parquet
      - data/fmu/Arm3Tracker.fmu
      - data/fmu/Arm3TrackerNative.fmu
      - data/ssp/throw.ssp
      - data/mcap/ocp

  ocp_muscles:
    cmd: >-
      python -m study.stages.ocp_muscles params.yaml --arm-fmu data/fmu/Arm3Native_fmi2.fmu
      --table data/tables/ocp_muscles.parquet
      --traj data/tables/ocp_muscles_trajectories.parquet
      --multistart data/tables/ocp_muscles_multistart.parquet
      --release data/tables/ocp_muscles_release.parquet
      --ssp data/ssp/throw_muscles.ssp --ssp-table data/tables/ocp_muscles_ssp.parquet
      --mcap data/mcap/ocp_muscles
    deps:
      - fmu_src
      - models/muscles/arm_planar.yaml
      - study/__init__.py
      - study/grids/__init__.py
      - study/grids/executors.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/ocp/__init__.py
      - study/ocp/ball.py
      - study/ocp/cosim.py
      - study/ocp/dense.py
      - study/ocp/kernels.py
      - study/ocp/muscle_cosim.py
      - study/ocp/muscle_runs.py
      - study/ocp/muscle_throw.py
      - study/ocp/runs.py
      - study/ocp/ssp_run.py
      - study/ocp/throw.py
      - study/ocp/transcription.py
      - study/params
      - study/stages/__init__.py
      - study/stages/ocp_muscles.py
      - data/fmu/Arm3Native_fmi2.fmu
    params:
      - viewer.log
      - study
      - ocp
    outs:
      - data/tables/ocp_muscles.parquet
      - data/tables/ocp_muscles_trajectories.parquet
      - data/tables/ocp_muscles_multistart.parquet
      - data/tables/ocp_muscles_release.parquet
      - data/tables/ocp_muscles_ssp.parquet
      - data/ssp/throw_muscles.ssp
      - data/mcap/ocp_muscles

  ocp_report:
    cmd: >-
      python -m study.stages.ocp_report params.yaml --table data/tables/ocp.parquet
      --traj data/tables/ocp_trajectories.parquet --refine data/tables/ocp_refine.parquet
      --closed-loop data/tables/ocp_closed_loop.parquet
      --sensitivity data/tables/ocp_sensitivity.parquet --bvp data/tables/bvp.parquet
      --multistart data/tables/ocp_multistart.parquet --release data/tables/ocp_release.parquet
      --robustness data/tables/ocp_robustness.parquet
      --muscles data/tables/ocp_muscles.parquet
      --muscles-traj data/tables/ocp_muscles_trajectories.parquet
      --muscles-multistart data/tables/ocp_muscles_multistart.parquet
      --muscles-ssp data/tables/ocp_muscles_ssp.parquet
      --out data/report_ocp
    deps:
      - fmu_src
      - study/__init__.py
      - study/bvp/__init__.py
      - study/bvp/tables.py
      - study/grids/__init__.py
      - study/grids/executors.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/ocp/__init__.py
      - study/ocp/ball.py
      - study/ocp/cosim.py
      - study/ocp/dense.py
      - study/ocp/figures.py
      - study/ocp/kernels.py
      - study/ocp/multistart.py
      - study/ocp/muscle_report.py
      - study/ocp/report.md
      - study/ocp/report.py
      - study/ocp/runs.py
      - study/ocp/ssp_run.py
      - study/ocp/templates/closed_loop.md
      - study/ocp/templates/muscle_throw.md
      - study/ocp/templates/reach.md
      - study/ocp/templates/refinement.md
      - study/ocp/templates/throw.md
      - study/ocp/templates/unforced.md
      - study/ocp/throw.py
      - study/ocp/transcription.py
      - study/params
      - study/report/__init__.py
      - study/report/markdown.py
      - study/report/plots.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/ocp_report.py
      - data/tables/ocp.parquet
      - data/tables/ocp_trajectories.parquet
      - data/tables/ocp_refine.parquet
      - data/tables/ocp_closed_loop.parquet
      - data/tables/ocp_sensitivity.parquet
      - data/tables/bvp.parquet
      - data/tables/ocp_multistart.parquet
      - data/tables/ocp_release.parquet
      - data/tables/ocp_robustness.parquet
      - data/tables/ocp_muscles.parquet
      - data/tables/ocp_muscles_trajectories.parquet
      - data/tables/ocp_muscles_multistart.parquet
      - data/tables/ocp_muscles_ssp.parquet
    params:
      - body
      - bvp.cases
      - bvp.branches.radius
      - report.dpi
      - ocp
    outs:
      - data/report_ocp

  models:
    cmd: >-
      python -m study.stages.models params.yaml --fmu-dir data/fmu/models
      --paper-fmu data/fmu/Arm3Native_fmi3.fmu --table data/tables/models.parquet
      --mcap data/mcap/models
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/model_mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/models/__init__.py
      - study/models/runs.py
      - study/params
      - study/stages/__init__.py
      - study/stages/models.py
      - models
      - data/fmu/Arm3Native_fmi3.fmu
    params:
      - viewer.log
      - study
      - models
    outs:
      - data/fmu/models
      - data/tables/models.parquet
      - data/mcap/models

  models_report:
    cmd: >-
      python -m study.stages.models_report --table data/tables/models.parquet
      --out data/report_models
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/models/__init__.py
      - study/models/report.md
      - study/models/report.py
      - study/report/__init__.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/models_report.py
      - data/tables/models.parquet
    outs:
      - data/report_models

  viewer_main:
    cmd: >-
      python -m study.stages.viewer params.yaml --mcap data/mcap --out data/report_viewer_main
      --families ivp bvp grids
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/params
      - study/report/__init__.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/viewer.py
      - study/viewer/__init__.py
      - study/viewer/report.md
      - study/viewer/report.py
      - study/viewer/server.py
      - study/viewer/shots.py
      - data/mcap/ivp
      - data/mcap/bvp
      - data/mcap/grids
    params:
      - viewer
    outs:
      - data/report_viewer_main

  viewer_ocp:
    cmd: >-
      python -m study.stages.viewer params.yaml --mcap data/mcap --out data/report_viewer_ocp
      --families ocp --continued
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/io/layout.py
      - study/io/mcap.py
      - study/io/runlog.py
      - study/io/scene.py
      - study/params
      - study/report/__init__.py
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/viewer.py
      - study/viewer/__init__.py
      - study/viewer/report.md
      - study/viewer/report.py
      - study/viewer/server.py
      - study/viewer/shots.py
      - data/mcap/ocp
    params:
      - viewer
    outs:
      - data/report_viewer_ocp

  report:
    cmd: >-
      python -m study.stages.report --out data/report --sections
      data/report_ivp/ivp.md data/report_bvp/bvp.md data/report_grids/grids.md
      data/report_ocp/ocp.md data/report_crosscheck/crosscheck.md data/report_models/models.md
      data/report_viewer_main/viewer.md data/report_viewer_ocp/viewer.md
    deps:
      - fmu_src
      - study/__init__.py
      - study/io/__init__.py
      - study/io/atomic.py
      - study/report/__init__.py
      - study/report/assemble.py
      - study/report/report.md
      - study/report/template.py
      - study/stages/__init__.py
      - study/stages/report.py
      - data/report_ivp
      - data/report_bvp
      - data/report_grids
      - data/report_ocp
      - data/report_crosscheck
      - data/report_models
      - data/report_viewer_main
      - data/report_viewer_ocp
    outs:
      - data/report

plots:
  - Table I trajectories (FMU, corrected model):
      template: linear
      x: t
      y:
        data/plots/ivp/I-1_upright.csv: [theta1, theta2, theta3]
        data/plots/ivp/I-2_upright.csv: [theta1, theta2, theta3]
        data/plots/ivp/I-3_upright.csv: [theta1, theta2, theta3]
        data/plots/ivp/I-4_upright.csv: [theta1, theta2, theta3]
