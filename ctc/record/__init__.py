"""The record of a closed-loop run: the result, its file's layout and formats, and a run folder's record file.

- :mod:`ctc.record.result`: :class:`~ctc.record.result.SimulationResult`, the record with its figures;
- :mod:`ctc.record.info`: :class:`~ctc.record.info.RunInfo`, the typed facts of a run beside its arrays;
- :mod:`ctc.record.layout`: the columns (names with units) of a record file;
- :mod:`ctc.record.files`: the formats (Parquet, CSV, npz), written and read;
- :mod:`ctc.record.parquet`: a minimal Parquet writer and reader for tables of float64 columns;
- :mod:`ctc.record.thrift`: Thrift's compact protocol, the encoding of Parquet's metadata, read checked;
- :mod:`ctc.record.npz`: npz records, written by NumPy and read header first;
- :mod:`ctc.record.folder`: the record file of a run folder.
"""
