"""
The radar layer: what the TI MMWCAS cascade records and how to read it.

- :mod:`.profile`: chirp profile from ``*.mmwave.json`` and derived timing.
- :mod:`.antenna`: TX/RX positions, firing order, RX permutation, subsets.
- :mod:`.capture` / :mod:`.capture_writer`: ``*_data.bin`` + ``*_idx.bin`` folders.
- :mod:`.calibration`: TI's cascade calibration ``.mat``.
- :mod:`.range_fft`: range spectrum of every chirp.
"""
