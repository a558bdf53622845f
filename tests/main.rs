//! One integration-test binary (keeps link time down); each module tests one area.
