"""Stage 1, the description: the model file (URDF + pm2e elements), structural elements, topology,
the PM2E graph, the immutable Mechanism and named poses. May import: errors, labelled."""
