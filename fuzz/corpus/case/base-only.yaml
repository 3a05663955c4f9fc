base: default.yaml
