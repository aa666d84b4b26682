# The one CI path: `cargo xtask ci` (format, features, clippy, docs, Chromium, the README's
# test command, model checks, `cargo xtask verify`), as .ci/run runs it. Every
# scenario is simulated once. The report page (target/rns/index.html, the
# figures inline) is the artifact a reviewer opens; the whole output folder
# (matrix, results.json, junit.xml, MCAP logs, plots) is uploaded beside it.
# Goldens are never written here.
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
          # The report page's browser test: the runner's preinstalled Chrome
          # (xtask ci installs Debian's chromium only when neither is there).
          CHROME: /usr/bin/google-chrome
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: rns-report
          path: |
            target/rns/index.html
            target/tmp/report_page/index.png
      - uses: actions/upload-artifact@v4
        if: always()
        with:
          name: rns-results
          path: target/rns/
