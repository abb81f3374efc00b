# Sensitivity report on every merge request: the same steps as the GitHub Actions workflow
# (ci/sensitivity-report.sh): reproduce, compare with data/baseline, check the paper's claims
# against docs/expected-claims.toml, publish report.html and the JUnit results.
sensitivity-report:
  image: rust:1.95
  stage: test
  script:
    - cargo build --release --locked -p dhis-cli
    - bash ci/sensitivity-report.sh target/release/dhis data/baseline sensitivity
  artifacts:
    when: always
    expose_as: "sensitivity report"
    paths:
      - sensitivity/report/
      - sensitivity/summary.md
      - sensitivity/compare.md
      - sensitivity/claims.md
    reports:
      junit:
        - sensitivity/compare.xml
        - sensitivity/claims.xml
