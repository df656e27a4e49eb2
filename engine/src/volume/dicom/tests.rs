//! Tests of the DICOM loader.
