"""Stage 1b, other model formats: importers that turn MJCF, Gepetto's URDF + YAML or xacro into the
same Mechanism a pm2e model file gives. May import: model, errors, labelled."""
