# Runs every scenario with compensation off and on, checks criteria and
# goldens (never writes them), and publishes the matrix and the logs.
name: verify
on: [push, pull_request]

jobs:
  verify:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - run: cargo test --workspace --locked
      # Appends matrix.md to $GITHUB_STEP_SUMMARY; exit 1 on a failed criterion or golden drift.
      - run: cargo xtask verify --quiet
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: rns-results
          path: target/rns/

  # A large sweep spread over machines: each shard runs every N-th case.
  sweep:
    runs-on: ubuntu-latest
    strategy:
      fail-fast: false
      matrix:
        shard: [1, 2, 3, 4]
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - run: cargo xtask verify --quiet --shard ${{ matrix.shard }}/4 --out target/rns-shard-${{ matrix.shard }}
        env:
          GITHUB_STEP_SUMMARY: ""   # the merge job writes the one summary
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: shard-${{ matrix.shard }}
          path: target/rns-shard-${{ matrix.shard }}/

  merge:
    needs: sweep
    if: always()
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - uses: actions/download-artifact@v4
        with:
          pattern: shard-*
          path: shards
      - run: cargo xtask merge shards/shard-1 shards/shard-2 shards/shard-3 shards/shard-4
