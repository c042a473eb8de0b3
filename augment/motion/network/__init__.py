"""The networks: building blocks (``layers``), the paper's model (``model``), the Simple baseline
(``simple``), the output space (``space``) and portable inference (``portable_forward``)."""
