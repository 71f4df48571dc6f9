# A GitHub Actions workflow that checks every model of a repository on each push and pull
# request. Copy it to .github/workflows/pm2e-check.yml in the repository that holds your
# models (here: models/*.urdf, each with its NAME.expect.toml beside it). See docs/ci-checks.md.
name: pm2e check

on: [push, pull_request]

jobs:
  models:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      # pm2e-pin from the package index; to use a copy of its repository instead:
      # pip install ./path/to/pm2e-pin
      - name: Install pm2e-pin
        run: python -m pip install pm2e-pin pytest
      # Every model: well formed, loads, assembles at its named poses, K computable, and equal
      # to the values it was signed off with. A non-zero exit fails the job.
      - name: Check the models
        run: pm2e check models/*.urdf --junit-xml pm2e-check.xml
      # The same checks as pytest tests (the pm2e plugin collects models with an expectation
      # file beside them), e.g. next to custom tests that use the pm2e_model and pm2e_pose fixtures.
      - name: Or as pytest tests
        run: python -m pytest models
      - name: Keep the JUnit report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: pm2e-check
          path: pm2e-check.xml
