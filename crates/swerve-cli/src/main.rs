//! The `swerve` command-line tool.

fn main() {
    println!("swerve");
}
