# The one CI path: `cargo xtask ci` (format, clippy, the README's test
# command, model checks, `cargo xtask verify`), as .ci/run runs it. Every
# scenario is simulated once. The outputs (matrix, results.json, junit.xml,
# MCAP logs, plots) are uploaded for review; goldens are never written here.
name: verify
on: [push, pull_request]

jobs:
  ci:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - uses: Swatinem/rust-cache@v2
      - run: bash .ci/run
        env:
          CI: "true"
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: rns-results
          path: target/rns/
