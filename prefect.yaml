# Deployments of the project's flows (`prefect deploy --all` from the repository root; README,
# "Deployments"). They run on a process work pool: a worker runs each flow in a subprocess of its
# own, in this checkout, with the project's result storage (where the task cache lives) and
# artifact store under .state/. A deployment run therefore shares its cache with `make reproduce`
# and `collabot run`: whatever one computed the others read back. `{{ $PWD }}` is the folder
# `prefect deploy` ran in, filled in when it runs.
name: collabot
prefect-version: 3.9.4

build: null
push: null

# Where the flow-run process finds the code: this checkout.
pull:
  - prefect.deployments.steps.set_working_directory:
      directory: "{{ $PWD }}"

definitions:
  work_pool: &pool
    name: collabot
    work_queue_name: default
    job_variables:
      working_dir: "{{ $PWD }}"
      env:
        COLLABOT_ARTIFACTS: "{{ $PWD }}/.state/artifacts"
        PREFECT_RESULTS_LOCAL_STORAGE_PATH: "{{ $PWD }}/.state/prefect/results"
        PREFECT_RESULTS_PERSIST_BY_DEFAULT: "true"

deployments:
  - name: quick
    description: Every table of the paper at reduced counts (configs/experiments/paper_quick.yaml), ~10-30 min on 2 cores.
    entrypoint: flows/paper_tables.py:paper_tables
    parameters:
      config: configs/experiments/paper_quick.yaml
    tags: [paper]
    work_pool: *pool

  - name: full
    description: The paper's full protocol (configs/experiments/paper.yaml), about an hour on 2 cores.
    entrypoint: flows/paper_tables.py:paper_tables
    parameters:
      config: configs/experiments/paper.yaml
    tags: [paper]
    work_pool: *pool

  - name: default
    description: The nightly benchmark (configs/nightly/default.yaml), compared with the previous night.
    entrypoint: flows/nightly_benchmark.py:nightly_benchmark
    parameters:
      config: configs/nightly/default.yaml
    tags: [nightly]
    schedules:
      - cron: "0 3 * * *"
        timezone: UTC
    work_pool: *pool
