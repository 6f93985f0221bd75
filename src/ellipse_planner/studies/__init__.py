"""What the notebooks compute, and nothing in the core imports.

========================  ==================================================================
module                    notebook
========================  ==================================================================
``derivation``            01: the paper's §3.1 formula as printed, a brute-force box
``box_monte_carlo``       02: the box against random admissible ellipses, tightness,
                          over-coverage of the exact uncertain set
``ga_tuning``             03: the GA's settings (``PAPER_GA_OPTIONS``, ``TUNED_GA_OPTIONS``)
                          and the seed studies
``beyond_the_box``        05: safe-set areas over time, the safe-set planning study
``sampling_planners``     06: the committed OMPL benchmarks (``load_results``)
``family_floor``          06: how short the gallery benchmark's cubic can be
========================  ==================================================================
"""
