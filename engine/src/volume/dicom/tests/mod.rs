//! Tests of the DICOM loader: synthetic series written here with
//! dicom-object (`write`), their values and geometry (`synthetic`), bad
//! files refused naming file and field (`malformed`), and the real data
//! `datasets-scripts/fetch-dicom` writes and exports (`fetched`).

mod fetched;
mod malformed;
mod synthetic;
mod write;
