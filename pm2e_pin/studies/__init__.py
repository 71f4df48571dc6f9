"""Stage 4, studies over many poses and designs: workspace maps, design sweeps, validation against
measurements, reproduction of the thesis, and their plots. May import: statics, kinematics, formats,
model, errors, labelled."""
