fn main() {
    eprintln!("onboard: the iceoryx2 loop is not built yet; see `host-sim zones` for the model");
    std::process::exit(2);
}
