// Rewrites an OpenVDB file with another compression, through OpenVDB's own io::File (pyopenvdb
// has no choice of compression). Built and run by tools/vdb_test_files.py:
//     g++ -std=c++17 tools/vdb_recompress.cpp -o vdb_recompress -lopenvdb -ltbb
//     vdb_recompress IN.vdb OUT.vdb FLAGS    # FLAGS: io::COMPRESS_* summed (0 none, 1 zip,
//                                            # 2 active mask, 4 blosc)
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <cstdlib>
#include <iostream>

int main(int argc, char** argv) {
    if (argc != 4) {
        std::cerr << "usage: vdb_recompress IN.vdb OUT.vdb FLAGS\n";
        return 2;
    }
    openvdb::initialize();
    openvdb::io::File in(argv[1]);
    in.open();
    openvdb::GridPtrVecPtr grids = in.getGrids();
    openvdb::MetaMap::Ptr meta = in.getMetadata();
    in.close();
    openvdb::io::File out(argv[2]);
    out.setCompression(static_cast<uint32_t>(std::atoi(argv[3])));
    out.write(*grids, *meta);
    out.close();
    return 0;
}
