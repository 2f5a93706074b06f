# Release wheels for the platforms this repository's CI machine cannot build: one abi3 wheel per
# platform (CPython >= 3.9) and an sdist. Every job installs what it built and runs the smoke test
# (.ci/wheel_smoke.py) from an empty folder; tags publish to PyPI. Checked by actionlint in .ci/run.
name: wheels

on:
  push:
    branches: [main]
    tags: ["v*"]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

jobs:
  linux:
    # manylinux2014 (glibc 2.17): installs on the Go1's Raspberry Pi 4 (glibc 2.28) and Jetson
    # boards (glibc 2.27) as on x86_64 PCs. aarch64 builds natively on an arm runner with the
    # generic CPU target, so a Pi 4's Cortex-A72 runs it.
    strategy:
      fail-fast: false
      matrix:
        include:
          - runner: ubuntu-24.04
            target: x86_64
          - runner: ubuntu-24.04-arm
            target: aarch64
    runs-on: ${{ matrix.runner }}
    steps:
      - uses: actions/checkout@v5
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
      - name: Build wheel
        uses: PyO3/maturin-action@v1
        env:
          RUSTFLAGS: "-C target-cpu=generic"
        with:
          target: ${{ matrix.target }}
          manylinux: "2014"
          args: --release --out dist
      - name: Smoke test the wheel
        run: |
          python -m venv /tmp/venv
          /tmp/venv/bin/pip install dist/*.whl
          mkdir /tmp/smoke && cd /tmp/smoke
          PATH=/tmp/venv/bin:$PATH python "$GITHUB_WORKSPACE/.ci/wheel_smoke.py"
      - uses: actions/upload-artifact@v6
        with:
          name: wheels-linux-${{ matrix.target }}
          path: dist

  macos:
    strategy:
      fail-fast: false
      matrix:
        include:
          - runner: macos-15-intel
            target: x86_64
          - runner: macos-15
            target: aarch64
    runs-on: ${{ matrix.runner }}
    steps:
      - uses: actions/checkout@v5
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
      - name: Build wheel
        uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.target }}
          args: --release --out dist
      - name: Smoke test the wheel
        run: |
          python -m venv /tmp/venv
          /tmp/venv/bin/pip install dist/*.whl
          mkdir /tmp/smoke && cd /tmp/smoke
          PATH=/tmp/venv/bin:$PATH python "$GITHUB_WORKSPACE/.ci/wheel_smoke.py"
      - uses: actions/upload-artifact@v6
        with:
          name: wheels-macos-${{ matrix.target }}
          path: dist

  windows:
    runs-on: windows-latest
    steps:
      - uses: actions/checkout@v5
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
          architecture: x64
      - name: Build wheel
        uses: PyO3/maturin-action@v1
        with:
          target: x64
          args: --release --out dist
      - name: Smoke test the wheel
        shell: bash
        run: |
          python -m venv venv
          venv/Scripts/pip install dist/*.whl
          mkdir smoke && cd smoke
          PATH="$GITHUB_WORKSPACE/venv/Scripts:$PATH" python "$GITHUB_WORKSPACE/.ci/wheel_smoke.py"
      - uses: actions/upload-artifact@v6
        with:
          name: wheels-windows-x64
          path: dist

  sdist:
    runs-on: ubuntu-24.04
    steps:
      - uses: actions/checkout@v5
      - uses: actions/setup-python@v6
        with:
          python-version: "3.11"
      - name: Build sdist
        uses: PyO3/maturin-action@v1
        with:
          command: sdist
          args: --out dist
      - name: Install from the sdist (builds with Rust) and smoke test
        run: |
          python -m venv /tmp/venv
          /tmp/venv/bin/pip install dist/*.tar.gz
          mkdir /tmp/smoke && cd /tmp/smoke
          PATH=/tmp/venv/bin:$PATH python "$GITHUB_WORKSPACE/.ci/wheel_smoke.py"
      - uses: actions/upload-artifact@v6
        with:
          name: wheels-sdist
          path: dist

  release:
    name: Publish to PyPI
    if: startsWith(github.ref, 'refs/tags/')
    needs: [linux, macos, windows, sdist]
    runs-on: ubuntu-24.04
    environment: pypi
    permissions:
      id-token: write
      contents: read
    steps:
      - uses: actions/download-artifact@v7
        with:
          pattern: wheels-*
          merge-multiple: true
          path: dist
      - name: Publish (trusted publishing)
        uses: PyO3/maturin-action@v1
        with:
          command: upload
          args: --non-interactive --skip-existing dist/*
