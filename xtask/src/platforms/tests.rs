use super::*;

#[test]
fn glibc_versions_are_read_from_objdump_lines() {
    let listing = "0000 DF *UND* 0000 (GLIBC_2.14) memcpy\n0000 DF *UND* 0000 GLIBC_2.2.5 free\n";
    assert_eq!(glibc_versions(listing), vec![(2, 14), (2, 2)]);
}

#[test]
fn non_version_glibc_tags_and_linked_in_math_are_found() {
    assert_eq!(glibc_tags("  0x0d696914 0x00 04 GLIBC_PRIVATE\n"), vec!["PRIVATE"]);
    assert_eq!(parse_version("PRIVATE"), None);
    assert_eq!(parse_version("2.2.5"), Some((2, 2)));
    assert_eq!(parse_version("2.17"), Some((2, 17)));
    assert!(defined_math(b"0000000180131a90 T pow\n0000000180131a00 T fmi2DoStep\n", "x.dll", "libmingwex").is_err());
    assert!(defined_math(b"0000000180131a90 T libm_pow\n                 U memcpy\n", "x.dll", "libmingwex").is_ok());
}

#[test]
fn imports_of_one_dll_stop_at_the_blank_line() {
    let listing = "\tDLL Name: msvcrt.dll\n\tvma:  Hint/Ord Member-Name Bound-To\n\t152564\t   84  exp\n\t152572\t   \
        99  free\n\n\tDLL Name: KERNEL32.dll\n\t152586\t  121  Sleep\n";
    assert_eq!(imported_functions(listing, "msvcrt.dll"), vec!["exp".to_string(), "free".to_string()]);
    assert_eq!(imported_dlls(listing), vec!["KERNEL32.dll".to_string(), "msvcrt.dll".to_string()]);
    assert!(is_windows_system_dll("KERNEL32.dll") && is_windows_system_dll("api-ms-win-core-synch-l1-2-0.dll"));
    assert!(!is_windows_system_dll("libgcc_s_seh-1.dll") && !is_windows_system_dll("libwinpthread-1.dll"));
}

#[test]
fn platform_lists_parse_and_refuse_unknown_names() {
    assert_eq!(parse_list("linux64,win64,aarch64-linux").unwrap(), ALL.to_vec());
    assert_eq!(parse_list("win64, win64").unwrap(), vec![Platform::Win64]);
    assert!(parse_list("darwin64").unwrap_err().contains("linux64, win64, aarch64-linux"));
    assert!(parse_list("").is_err());
}
