# Frame-timing regression runs across machines and commits (README: "Regression
# history in CI"). Every push to main fans out one job per scene file and
# runner; each job is one `loupe bench` whose JSON result is an artifact. The
# gather job files every result into the history store (plain JSON files kept
# on the `bench-history` branch), writes the static site and fails when the
# latest commit regressed against the series (`loupe history check`).
#
# What a team changes: the scene files in `matrix.scene`; the runners in
# `matrix.runner` (labels of its self-hosted GPU runners, and the LOUPE_DEVICE
# substring that picks the GPU on each); the frames per scenario; the branch
# that keeps the store.
name: bench

on:
  push:
    branches: [main]
  workflow_dispatch:

permissions:
  contents: write

jobs:
  bench:
    name: bench ${{ matrix.runner.name }} ${{ matrix.scene }}
    runs-on: ${{ matrix.runner.labels }}
    # lavapipe runs in Debian 12 (what ci/setup installs for); GPU runners
    # run on the host, whose driver the container would not see.
    container: ${{ matrix.runner.container }}
    strategy:
      fail-fast: false
      matrix:
        scene:
          - tools/scenes/phantom-lens.toml
          - tools/scenes/phantom-edit.toml
          - tools/scenes/head-ct-lens.toml
        runner:
          - name: lavapipe
            labels: [ubuntu-latest]
            container: debian:12
            device: llvmpipe
          - name: nvidia
            labels: [self-hosted, linux, gpu-nvidia]
            container: ""
            device: NVIDIA
    env:
      LOUPE_DEVICE: ${{ matrix.runner.device }}
    steps:
      - name: Tools the container lacks
        if: matrix.runner.container != ''
        run: apt-get update -qq && apt-get install -y -qq --no-install-recommends git curl ca-certificates build-essential
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - name: System packages and datasets
        run: |
          ci/setup
          datasets-scripts/fetch
      - name: Build
        run: cargo build --release -p loupe-tools
      - name: Bench
        run: |
          mkdir -p out/bench
          target/release/loupe bench --scene ${{ matrix.scene }} --frames 20 --warmup 3 --json out/bench/${{ matrix.runner.name }}-${{ strategy.job-index }}.json
      - uses: actions/upload-artifact@v4
        with:
          name: bench-${{ matrix.runner.name }}-${{ strategy.job-index }}
          path: out/bench/*.json
          if-no-files-found: error

  history:
    needs: bench
    # Gather what finished even when a runner failed: the others' results count.
    if: ${{ !cancelled() }}
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - name: Tools the container lacks
        run: apt-get update -qq && apt-get install -y -qq --no-install-recommends git curl ca-certificates build-essential
      - uses: actions/checkout@v4
        with:
          # `history add` dates each result by its commit's date from git.
          fetch-depth: 0
      - uses: dtolnay/rust-toolchain@stable
      - name: System packages
        run: ci/setup
      - name: Build
        run: cargo build --release -p loupe-tools
      - uses: actions/download-artifact@v4
        with:
          pattern: bench-*
          merge-multiple: true
          path: out/results
      - name: The store so far (branch bench-history)
        run: |
          git config --global --add safe.directory "$PWD"
          if git fetch -q origin bench-history; then
            git worktree add -q -B bench-history out/store FETCH_HEAD
          else
            git worktree add -q --detach out/store
            git -C out/store checkout -q --orphan bench-history
            git -C out/store rm -rfq .
          fi
      - name: File the results and write the site
        run: |
          target/release/loupe history add out/results/*.json --store out/store/history
          target/release/loupe history site --store out/store/history -o out/site
      - uses: actions/upload-artifact@v4
        with:
          name: history-site
          path: out/site
      - name: Keep the store
        run: |
          cd out/store
          git add -A
          git -c user.name="loupe bench" -c user.email="bench@localhost" commit -q -m "history: ${GITHUB_SHA}" || true
          git push -q origin bench-history
      - name: Regressed against the series?
        run: target/release/loupe history check --store out/store/history
