//! `tines-plugin-host PLUGIN`: runs one plugin in its own process for a host that
//! isolates it (`isolate: process` in the config). Not meant to be started by hand: it
//! speaks the host's binary protocol on stdin and stdout and finds the shared memory at
//! descriptor 3.

fn main() {
    tines_host::isolate::child_main()
}
