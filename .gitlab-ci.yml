# Frame-timing regression runs across machines and commits, the GitLab twin of
# .github/workflows/bench.yml (README: "Regression history in CI"): one job per
# scene file and runner, each one `loupe bench` with its JSON result as an
# artifact, then a gather job that files them into the history store, writes
# the static site and fails when the latest commit regressed (`loupe history
# check`). The store is kept in the cache `loupe-history` and as an artifact
# of the gather job; for a store that outlives caches, push history-store/ to
# a branch with a project token.
#
# What a team changes: the scene files in SCENE, the runner tags in RUNNER
# (its GPU runners' tags) with the LOUPE_DEVICE substring that picks the GPU,
# the frames per scenario.
stages:
  - bench
  - history

variables:
  GIT_DEPTH: "0"

bench:
  stage: bench
  # Debian 12 with Rust (what ci/setup installs for); a GPU runner's executor
  # must pass its GPU through (docker: gpus = "all"), or be a shell runner.
  image: rust:1-bookworm
  tags:
    - $RUNNER
  parallel:
    matrix:
      - RUNNER: lavapipe
        LOUPE_DEVICE: llvmpipe
        SCENE:
          - tools/scenes/phantom-lens.toml
          - tools/scenes/phantom-edit.toml
          - tools/scenes/head-ct-lens.toml
      - RUNNER: gpu-nvidia
        LOUPE_DEVICE: NVIDIA
        SCENE:
          - tools/scenes/phantom-lens.toml
          - tools/scenes/phantom-edit.toml
          - tools/scenes/head-ct-lens.toml
  script:
    - ci/setup
    - datasets-scripts/fetch
    - cargo build --release -p loupe-tools
    - mkdir -p out/bench
    - target/release/loupe bench --scene $SCENE --frames 20 --warmup 3 --json out/bench/$CI_JOB_ID.json
  artifacts:
    paths:
      - out/bench/
    expire_in: 30 days

history:
  stage: history
  image: rust:1-bookworm
  needs:
    - job: bench
      artifacts: true
  when: always
  cache:
    key: loupe-history
    paths:
      - history-store/
  script:
    - ci/setup
    - cargo build --release -p loupe-tools
    - target/release/loupe history add out/bench/*.json --store history-store
    - target/release/loupe history site --store history-store -o out/site
    - target/release/loupe history check --store history-store
  artifacts:
    when: always
    paths:
      - out/site/
      - history-store/
    expire_in: 90 days
