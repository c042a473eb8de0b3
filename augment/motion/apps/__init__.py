"""Applications of a trained model: encode, decode, retarget, interpolate, extrapolate, retime
(``edit``), projection onto the model (``edit_project``) and long sequences as cross-faded
segments (``chain``)."""
