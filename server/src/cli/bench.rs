//! `servoarena bench`: figures printed, not asserted (DESIGN §5).

pub fn run(_iterations: usize) -> Result<(), Box<dyn std::error::Error>> {
    Err("bench is not built yet".into())
}
