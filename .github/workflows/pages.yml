# Build the documentation site (docs/) and publish it with GitHub Pages.
name: Documentation

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read
  pages: write
  id-token: write

concurrency:
  group: pages
  cancel-in-progress: false

jobs:
  build:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.12"
      - name: Install singscan with the documentation tools
        run: pip install -e '.[docs]'
      - name: Build (warnings are errors; the examples run)
        run: sphinx-build -W -n --keep-going -b html docs build/docs
      - uses: actions/upload-pages-artifact@v3
        with:
          path: build/docs

  deploy:
    if: github.event_name != 'pull_request'
    needs: build
    runs-on: ubuntu-latest
    environment:
      name: github-pages
      url: ${{ steps.deployment.outputs.page_url }}
    steps:
      - id: deployment
        uses: actions/deploy-pages@v4
